"""The ROS side of the shared interface: QoS profiles, message builders and ``run_node``.

The names themselves (topics, joints, channels, event names, block layout, stamps) are pure and
live in :mod:`blade_sim.interface`; they are re-exported here for the nodes. Documented in
msg_docs/ (one page per topic); change both together.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

from ..interface import *  # noqa: F403  (the shared names, pure: blade_sim/interface.py)
from ..errors import shorten
from ..lifetime import PARENT_ENV, exit_with_parent
from ..interface import RECEIPTS, rig_clock, seconds_to_ns

#: Measurement streams: reliable so that recorders and tools receive them, and deep: a reliable
#: KEEP_LAST *writer* drops its oldest samples once `depth` are unacknowledged, and then no reader
#: gets them. 5000 samples = 2.5 s of acknowledgement delay at 2× real time (a busy process).
MEASUREMENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=5000,
                             reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.VOLATILE)
#: The stamped commands (/excitation/command): reliable, deep (a schedule is sent ahead in
#: bursts: a KEEP_LAST history that overflows would drop commands) and transient local, so that
#: a simulator or recorder whose subscription matches a moment after the first commands went
#: out still receives them (a late joiner gets at most the last 1000 messages; stamped in the
#: past, they count as late).
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The operator's unstamped setpoint (/tunnel/airspeed_setpoint): reliable and volatile, what
#: ``ros2 topic pub`` offers by default.
SETPOINT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                          reliability=ReliabilityPolicy.RELIABLE,
                          durability=DurabilityPolicy.VOLATILE)
#: Programme marks (/excitation/programme): sent ahead of time; kept for subscribers that match
#: late (the analyzer cuts the stream at them).
PROGRAMME_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                           reliability=ReliabilityPolicy.RELIABLE,
                           durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Rig events (/blade/events): kept for late joiners (the configuration event comes first, and a
#: recorder or analyzer that matches a moment later still gets it).
EVENT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Per-point results (/analysis/points, /analysis/flutter): kept for late joiners (a
#: `ros2 topic echo --once` started late sees the latest point).
RESULT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: Metrics and statuses.
STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: /clock: reliable depth 10 (rclpy's TimeSource subscribes best-effort, which matches).
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE)


#: Receipts (/blade/receipts): each consumer's newest sample, for the simulator's flow control.
RECEIPT_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.VOLATILE)
#: Sample time between two receipts of a consumer [ns] (and a wall-clock receipt every
#: RECEIPT_WALL_PERIOD s, so that a rig waiting for its consumers hears from them).
RECEIPT_PERIOD_NS = 250_000_000
RECEIPT_WALL_PERIOD = 0.5


class Receipts:
    """A consumer's receipts on ``blade/receipts`` (``std_msgs/Header``: ``stamp`` = the newest
    sample it has taken, ``frame_id`` = its node name): every :data:`RECEIPT_PERIOD_NS` of
    sample time and every :data:`RECEIPT_WALL_PERIOD` s of wall time. A simulator in fast mode
    with ``wait_for_consumers`` never runs further ahead of the slowest consumer than its
    subscriptions hold, so a consumer that falls behind slows the rig instead of losing
    samples (msg_docs/topics/blade_receipts.md)."""

    def __init__(self, node: object) -> None:
        from rclpy.clock import Clock, ClockType
        from std_msgs.msg import Header

        self._header = Header
        self._node = node
        self._pub = node.create_publisher(Header, RECEIPTS, RECEIPT_QOS)  # type: ignore[attr-defined]
        self.newest_ns = 0
        self._sent_ns = -1
        node.create_timer(RECEIPT_WALL_PERIOD, self.send,  # type: ignore[attr-defined]
                          clock=Clock(clock_type=ClockType.STEADY_TIME))

    def heard(self, stamp_ns: int) -> None:
        """A sample stamped ``stamp_ns`` has been taken."""
        if stamp_ns > self.newest_ns:
            self.newest_ns = stamp_ns
            if stamp_ns - self._sent_ns >= RECEIPT_PERIOD_NS:
                self.send()

    def reset(self) -> None:
        """Simulated time went back (a new run): start the receipts afresh."""
        self.newest_ns, self._sent_ns = 0, -1
        self.send()

    def send(self) -> None:
        msg = self._header()
        ns_to_stamp(self.newest_ns, msg.stamp)
        msg.frame_id = self._node.get_fully_qualified_name()  # type: ignore[attr-defined]
        try:
            self._pub.publish(msg)
        except Exception:  # noqa: BLE001  (the context is shutting down)
            return
        self._sent_ns = self.newest_ns


#: Blocks of samples (``block_samples`` each): a fast tick may publish many at once; 1000 blocks
#: are 20 s of data at 20 samples per block.
BLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)


def stamp_to_seconds(stamp: object) -> float:
    """builtin_interfaces/Time → float seconds."""
    return stamp.sec + stamp.nanosec * 1e-9  # type: ignore[attr-defined]


def seconds_to_stamp(seconds: float, msg_time: object) -> object:
    """Fill a builtin_interfaces/Time from float seconds, rounding to the nearest nanosecond."""
    return ns_to_stamp(seconds_to_ns(seconds), msg_time)


def stamp_to_ns(stamp: object) -> int:
    """builtin_interfaces/Time → integer nanoseconds."""
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)  # type: ignore[attr-defined]


def ns_to_stamp(ns: int, msg_time: object) -> object:
    """Fill a builtin_interfaces/Time from integer nanoseconds."""
    msg_time.sec, msg_time.nanosec = divmod(int(ns), 1_000_000_000)  # type: ignore[attr-defined]
    return msg_time


#: Seconds rclpy's own teardown of a node (after the node's ``release``) may take before the
#: process exits anyway (see run_node): it takes milliseconds, and was seen to block for good.
TEARDOWN_TIMEOUT = 60.0
#: Seconds to let rclpy's signal thread finish shutting the context down before teardown.
SIGNAL_SETTLE_TIME = 1.0


#: Set to 1 in a node's environment to make it exit when its parent process dies (the campaign
#: runner sets it for --processes); a node started by `ros2 run` does so in any case.
EXIT_WITH_PARENT = PARENT_ENV


def _parent_death_signal() -> None:
    """SIGTERM when the parent dies (Linux), for a node started by ``ros2 run`` — which does not
    forward SIGTERM to the node it started, so a SIGTERM to ``ros2 run`` would orphan it — or
    by a parent that asks for it (``BLADE_TUNNEL_EXIT_WITH_PARENT=<its pid>``: the campaign
    runner; a parent killed while this node was still importing is found too). A node started
    from a shell keeps running when the shell exits, as any process does."""
    import os

    asked = os.environ.get(EXIT_WITH_PARENT, "")
    if asked.isdigit() and asked != "1":
        exit_with_parent(int(asked))
        return
    parent = os.getppid()
    try:
        with open(f"/proc/{parent}/cmdline", "rb") as f:
            words = [w.decode(errors="replace") for w in f.read().split(b"\0") if w]
    except OSError:
        words = []
    by_ros2_run = any(os.path.basename(w) == "ros2" for w in words) and "run" in words
    if by_ros2_run or asked == "1":
        exit_with_parent(parent)


def namespace_argument(argv: list[str]) -> str | None:
    """The namespace a command line's ROS arguments give (``-r __ns:=/rig1``, ``--remap
    __ns:=/rig1`` or ``-r <node>:__ns:=/rig1``), None if none."""
    found = None
    for rule in _remap_rules(argv):
        old, _, new = rule.partition(":=")
        if old == "__ns" or old.endswith(":__ns"):
            found = new
    return found


def _remap_rules(argv: list[str]) -> list[str]:
    rules: list[str] = []
    in_ros = False
    for i, arg in enumerate(argv):
        if arg == "--ros-args":
            in_ros = True
        elif arg == "--":
            in_ros = False
        elif in_ros and arg in ("-r", "--remap") and i + 1 < len(argv):
            rules.append(argv[i + 1])
    return rules


def with_rig_clock(argv: list[str]) -> list[str]:
    """``argv`` with ``-r /clock:=<ns>/clock`` added when it puts the node in a namespace and
    does not remap ``/clock`` itself: a namespaced rig keeps its simulated time to itself
    (``-r /clock:=/clock`` keeps the global clock)."""
    namespace = namespace_argument(argv)
    if not namespace or namespace.rstrip("/") == "":
        return argv
    if any(rule.partition(":=")[0] in ("/clock", "clock") or rule.partition(":=")[0]
           .endswith(":/clock") for rule in _remap_rules(argv)):
        return argv
    return [*argv, "--ros-args", "-r", f"/clock:={rig_clock(namespace)}"]


def usage(node_class: Any, package: str, executable: str) -> str:
    """``--help``: what the node is, how to run it, and every parameter with its type,
    default, range and description (from the node's declarations)."""
    import sys

    import rclpy
    from rclpy.context import Context
    from rclpy.node import Node
    from rclpy.signals import SignalHandlerOptions

    module = sys.modules[node_class.__module__]
    summary = (module.__doc__ or node_class.__doc__ or "").strip().split("\n\n")[0].replace("``", "")
    lines = [summary, "", f"usage: ros2 run {package} {executable} [--ros-args -p NAME:=VALUE ... "
             "| --params-file FILE | -r __ns:=/NAMESPACE]", "", "parameters:"]
    context = Context()
    rclpy.init(args=[executable], context=context, domain_id=0,
               signal_handler_options=SignalHandlerOptions.NO)
    try:
        node = Node(f"{executable}_help", context=context, start_parameter_services=False)
        node_class.declare_node_parameters(node)
        for name in sorted(node._parameters):  # noqa: SLF001
            if name in ("use_sim_time", "start_type_description_service"):
                continue
            d = node.describe_parameters([name])[0]
            value = node.get_parameter(name).value
            ranges = ""
            if d.floating_point_range:
                r = d.floating_point_range[0]
                ranges = f", {r.from_value:g} … {r.to_value:g}"
            elif d.integer_range:
                r = d.integer_range[0]
                ranges = f", {r.from_value} … {r.to_value}"
            live = "read-only" if d.read_only else "live"
            lines.append(f"  {name} = {value!r} ({type(value).__name__}{ranges}, {live}): "
                         f"{d.description}")
        node.destroy_node()
    finally:
        rclpy.try_shutdown(context=context)
    lines += ["", "Interface: msg_docs/nodes/" + executable + ".md"]
    return "\n".join(lines)


def run_node(node_class: Any, args: list[str] | None = None, *, sim_time: bool = False,
             package: str = "", executable: str = "") -> int:
    """Standard ``main``: init, spin, exit 0 on SIGINT/SIGTERM, clean up.

    * ``--help`` (or ``-h``) prints the node's parameters and exits 0; any other argument that
      is not a ROS argument is refused (status 2).
    * A node that cannot start — a bad, mistyped or out-of-range parameter, a parameter the
      node does not declare, a bad blade file, programme or bag — prints one line
      ``<executable>: error: <why>`` and exits with status 2 (no traceback; set
      ``BLADE_TUNNEL_DEBUG=1`` for one).
    * While running, an exception in a callback is logged (at most once a second) and the node
      goes on: no message kills a node.
    * A node that sets ``exit_requested`` (the replay at the end of its bag) exits with 0, or
      with its ``exit_status`` (the recorder on a full disk: 1).
    * The node gets SIGTERM when its parent process dies (``ros2 run`` does not forward it).

    ``sim_time=True`` defaults ``use_sim_time`` to true (``-p use_sim_time:=false`` on the
    command line still wins).
    """
    import os
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
    from rclpy.utilities import remove_ros_args

    argv = list(sys.argv if args is None else args)
    prog = executable or os.path.basename(argv[0])
    rest = remove_ros_args(args=argv)[1:]
    if any(a in ("-h", "--help") for a in rest):
        print(usage(node_class, package, prog))
        return 0
    if rest:
        print(f"{prog}: error: unexpected arguments {rest}; ROS arguments go after --ros-args "
              "(e.g. --ros-args -p airspeed:=15.0)", file=sys.stderr)
        return 2
    if sim_time and not any(a.startswith("use_sim_time:=") for a in argv):
        argv += ["--ros-args", "-p", "use_sim_time:=true"]
    argv = with_rig_clock(argv)
    _parent_death_signal()
    debug = bool(os.environ.get("BLADE_TUNNEL_DEBUG"))
    prepare = getattr(node_class, "prepare", None)
    if prepare is not None:
        stopped = _prepare(prepare, prog, debug)
        if stopped is not None:
            return stopped
    node = None
    executor = None
    status = 0
    try:
        try:
            rclpy.init(args=argv)
            node = node_class()
            unknown = sorted(set(node._parameter_overrides) - set(node._parameters))  # noqa: SLF001
            if unknown:
                raise ValueError(f"unknown parameter{'s' if len(unknown) > 1 else ''} "
                                 f"{', '.join(unknown)} (see `--help`; a params file's /** "
                                 "section applies to every node)")
        except (KeyboardInterrupt, ExternalShutdownException):
            raise
        except Exception as exc:
            if debug:
                raise
            print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
            status = 2
            return status
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        logger = node.get_logger()
        # A bounded wait: rclpy's SIGINT/SIGTERM handler shuts the context down, but its wake-up
        # of a blocked rcl_wait was seen to be lost (about 1 exit in 12); re-checking ok() every
        # 0.25 s bounds the exit time instead of hanging.
        while rclpy.ok() and not getattr(node, "exit_requested", False):
            try:
                executor.spin_once(timeout_sec=0.25)
            except (KeyboardInterrupt, ExternalShutdownException):
                raise
            except Exception as exc:  # noqa: BLE001  (a bad message must not kill the node)
                if not rclpy.ok():
                    break  # a callback was running when SIGINT/SIGTERM shut the context down
                logger.error(f"a callback failed and was skipped: {_one_line(exc)}",
                             throttle_duration_sec=1.0)
        status = int(getattr(node, "exit_status", 0) or 0)   # a node that ended on a failure
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        # rclpy's own teardown was seen to block, rarely, inside Node.destroy_node() ->
        # destroy_when_not_in_use() while holding the GIL, racing rclpy's signal thread as it
        # shuts the context down. Wait for that thread first (time.sleep releases the GIL);
        # if the teardown still blocks, faulthandler's C-level watchdog (it needs no GIL)
        # dumps the stacks and ends the process with status 1 instead of hanging.
        import faulthandler
        import time

        if node is not None and not getattr(node, "exit_requested", False):
            time.sleep(SIGNAL_SETTLE_TIME)
        # the node's own teardown first, with no time limit (a recorder closing a large bag,
        # an analyzer ending its worker: seconds on a slow machine); only rclpy's is watched
        release = getattr(node, "release", None)
        if release is not None:
            try:
                release()
            except Exception as exc:  # noqa: BLE001
                print(f"{prog}: error while stopping: {_one_line(exc)}", file=sys.stderr)
                status = status or 1
        faulthandler.dump_traceback_later(TEARDOWN_TIMEOUT, exit=True)
        try:
            if executor is not None and node is not None:
                executor.remove_node(node)
            if node is not None:
                node.destroy_node()
            rclpy.try_shutdown()
        finally:
            faulthandler.cancel_dump_traceback_later()
    return status


def _prepare(prepare: Callable[[], None], prog: str, debug: bool) -> int | None:
    """Run the node class's ``prepare()`` (load or compile the kernels it needs, saying so)
    before ``rclpy.init``: a compilation can take a minute, and a SIGINT or SIGTERM meanwhile
    ends the process at once with status 0 and one line, with no rclpy context half made.
    Returns the exit status if the node is not to start, else None."""
    import signal
    import sys

    def said(signum: int) -> str:
        return f"{prog}: {signal.Signals(signum).name} while loading the simulation kernels; stopped"

    # No exception is raised from the Python-level handler: the main thread may be running a
    # ctypes callback of native code (numba's object-cache notification from LLVM), where an
    # exception is printed as "Exception ignored ..." and swallowed. The C-level handler
    # writes the signal to a wakeup socket; a thread waiting on it ends the process at once
    # (nothing needs tearing down before rclpy.init; numba writes its cache atomically).
    watcher = _SignalWatcher(said)
    previous = {s: signal.signal(s, watcher.note) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        prepare()
    except Exception as exc:
        if debug:
            raise
        print(f"{prog}: error: {_one_line(exc)}", file=sys.stderr)
        return 2
    finally:
        watcher.close()
        for s, handler in previous.items():
            signal.signal(s, handler)
    if watcher.signalled is not None:          # came as the preparation ended
        print(said(watcher.signalled), file=sys.stderr)
        return 0
    return None


class _SignalWatcher:
    """While a node prepares: a thread woken by Python's signal wakeup fd (written by the
    C-level handler even while the main thread is in native code) that, on a SIGINT or
    SIGTERM, writes the line and ends the process with status 0."""

    def __init__(self, said: Callable[[int], str]) -> None:
        import signal
        import socket
        import threading

        self.signalled: int | None = None
        self._reader, self._writer = socket.socketpair()
        self._writer.setblocking(False)
        self._done = threading.Event()
        self._exiting = threading.Lock()       # the watcher's exit or close(), not both
        self._said = said
        self._thread: threading.Thread | None = None
        try:
            self._previous_fd = signal.set_wakeup_fd(self._writer.fileno(),
                                                     warn_on_full_buffer=False)
        except ValueError:        # not the main thread (an embedding program): no watcher
            self._previous_fd = None
            self._done.set()
            return
        self._thread = threading.Thread(target=self._watch, name="signal watcher", daemon=True)
        self._thread.start()

    def note(self, signum: int, _frame: object) -> None:
        """The Python-level handler: only remembers the signal (never raises)."""
        self.signalled = signum

    def _watch(self) -> None:
        import os
        import sys

        try:
            data = self._reader.recv(1)
        except OSError:
            return
        with self._exiting:
            if not data or self._done.is_set():
                return
            for stream in (sys.stdout, sys.stderr):
                try:
                    stream.flush()
                except Exception:  # noqa: BLE001  (a closed or busy stream: the line still goes)
                    pass
            os.write(2, (self._said(data[0]) + "\n").encode())
            os._exit(0)

    def close(self) -> None:
        import signal

        with self._exiting:                    # blocks for good if the watcher is exiting
            if self._done.is_set():
                return
            self._done.set()
        if self._previous_fd is not None:
            signal.set_wakeup_fd(self._previous_fd)
        try:
            self._writer.send(b"\0")           # wake the watcher: it sees done and returns
        except OSError:
            pass
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        for sock in (self._writer, self._reader):
            sock.close()


def _one_line(exc: BaseException) -> str:
    """An exception as one line: its message, or its type if it has none; an rclpy parameter
    exception as ``parameter NAME: why``."""
    from rclpy.exceptions import ParameterException

    if isinstance(exc, ParameterException):       # rclpy's text is "<why>: <name>"
        why, _, name = " ".join(str(exc).split()).rpartition(": ")
        why = why.split("Reason: ", 1)[-1]
        return shorten(f"parameter {name}: {why}" if why else f"parameter {name}")
    text = shorten(" ".join(str(exc).split()))
    return text or type(exc).__name__
