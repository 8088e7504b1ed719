"""The ROS side of the shared interface: QoS profiles, message builders and ``run_node``.

The names themselves (topics, joints, channels, event names, block layout, stamps) are pure and
live in :mod:`blade_sim.interface`; they are re-exported here for the nodes. Documented in
msg_docs/ (one page per topic); change both together.
"""

from __future__ import annotations

from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy)

from ..interface import *  # noqa: F401,F403  (the shared names, pure: blade_sim/interface.py)
from ..interface import BLOCK_TIME, seconds_to_ns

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
#: Metrics and statuses.
STATUS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)
#: /clock: reliable depth 10 (rclpy's TimeSource subscribes best-effort, which matches).
CLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                       reliability=ReliabilityPolicy.RELIABLE)


#: Blocks of samples (``block_samples`` each): a fast tick may publish many at once; 1000 blocks
#: are 20 s of data at 20 samples per block.
BLOCK_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000,
                       reliability=ReliabilityPolicy.RELIABLE,
                       durability=DurabilityPolicy.VOLATILE)


def block_layout(channels: list[str], samples: int) -> list:
    """The MultiArrayLayout dims of a measurement block: [samples, 1 + channels], row-major."""
    from std_msgs.msg import MultiArrayDimension

    width = 1 + len(channels)
    return [MultiArrayDimension(label="samples", size=samples, stride=samples * width),
            MultiArrayDimension(label="|".join([BLOCK_TIME, *channels]), size=width,
                                stride=width)]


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


#: Seconds the node teardown may take before the process exits anyway (see run_node).
TEARDOWN_TIMEOUT = 5.0
#: Seconds to let rclpy's signal thread finish shutting the context down before teardown.
SIGNAL_SETTLE_TIME = 1.0


def run_node(node_class: type, args: list[str] | None = None, *, sim_time: bool = False) -> int:
    """Standard ``main``: init, spin, exit 0 on SIGINT/SIGTERM, clean up.

    A node that cannot start (bad parameter, blade file, programme or bag: a ``ValueError`` or
    ``OSError`` from its constructor) prints one line saying why and exits with status 2.

    ``sim_time=True`` defaults ``use_sim_time`` to true (a later ``-p use_sim_time:=false``
    on the command line still wins).
    """
    import sys

    import rclpy
    from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

    argv = list(sys.argv if args is None else args)
    if sim_time:
        argv = [argv[0], "--ros-args", "-p", "use_sim_time:=true", *argv[1:]]
    rclpy.init(args=argv)
    node = None
    executor = None
    status = 0
    try:
        node = node_class()
        executor = SingleThreadedExecutor()
        executor.add_node(node)
        # A bounded wait: rclpy's SIGINT/SIGTERM handler shuts the context down, but its wake-up
        # of a blocked rcl_wait was seen to be lost (about 1 exit in 12); re-checking ok() every
        # 0.25 s bounds the exit time instead of hanging.
        while rclpy.ok():
            try:
                executor.spin_once(timeout_sec=0.25)
            except Exception:
                if rclpy.ok():
                    raise
                break  # a callback was running when SIGINT/SIGTERM shut the context down
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ValueError, OSError) as exc:  # bad parameter, blade file, programme or bag
        print(f"{argv[0]}: error: {exc}", file=sys.stderr)
        status = 2
    finally:
        # rclpy's own teardown was seen to block, rarely, inside Node.destroy_node() ->
        # destroy_when_not_in_use() while holding the GIL, racing rclpy's signal thread as it
        # shuts the context down. Wait for that thread first (time.sleep releases the GIL);
        # if the teardown still blocks, faulthandler's C-level watchdog (it needs no GIL)
        # dumps the stacks and ends the process with status 1 instead of hanging.
        import faulthandler
        import time

        if node is not None:
            time.sleep(SIGNAL_SETTLE_TIME)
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
