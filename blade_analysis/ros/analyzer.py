"""The ``analyzer`` node: the signal analyzer of the rig, live on the measurement stream.

A thin adapter around :class:`blade_analysis.stream.StreamAnalyzer`, the pipeline that
``blade-tunnel bag analyze`` (:func:`blade_analysis.offline.analyze_bag`) runs too. Two tiers, both
driven by the message stamps (not by timers), so that the same samples give the same numbers live
and offline:

* **rolling** — the last ``window`` seconds of each chosen channel; at every sample whose stamp
  is a multiple of ``update_period``, per-channel metrics on ``/analysis/metrics`` and the Welch
  PSDs on ``/analysis/psd`` (:mod:`blade_analysis.rolling`);
* **per test point** — the stream is cut into airspeed plateaus
  (:class:`blade_analysis.points.PointSegmenter`); each closed point is analysed (modal
  identification of a pluck decay, LCO metrics, motion class, forced response) in a worker
  process, one point at a time and in order, so that the subscription keeps draining (no GIL
  shared with the analysis), and published on ``/analysis/points``; the mode tracks and the
  three flutter-speed predictions follow on ``/analysis/flutter``.

The stream ends at the rig's "finished" event on ``/blade/events``: the point in progress is
closed at that event's sample, as the offline analysis closes it at the end of the bag. When
the stamps jump backwards (a bag replayed again, a rig restarted) the analyzer starts afresh:
windows, points, tracks and predictions are reset, not mixed with the old run's.

Keys: msg_docs/topics/analysis_metrics.md, analysis_points.md, analysis_flutter.md.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
import threading
from collections import deque
from concurrent.futures import Future, ProcessPoolExecutor

import numpy as np

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from blade_sim import wire
from blade_sim.lifetime import exit_with_parent
from blade_sim.ros import interfaces as itf
from blade_sim.threads import BLAS_THREAD_VARIABLES, one_thread_in_children

from ..points import (FlutterSummary, PointResult, PointSettings, TestPoint,
                      analyze_and_predict)
from ..rolling import format_metrics
from ..stream import MetricsUpdate, StreamAnalyzer, StreamSettings
from ..wire import flutter_message, point_message

__all__ = ["AnalyzerNode", "STREAM_END", "main"]

#: Samples an analyzer following the programme holds while it waits for the horizon (60 s at
#: 1 kHz); beyond that it analyses without it, with a warning.
MAX_HELD_SAMPLES = 60_000

DEFAULT_CHANNELS = list(itf.DEFAULT_ANALYSIS_CHANNELS)
#: The status name of the end-of-stream report on /analysis/metrics.
STREAM_END = itf.STREAM_END_NAME


class AnalyzerNode(Node):
    """Rolling-window metrics of the measured channels."""

    @staticmethod
    def declare_node_parameters(node: Node) -> None:
        """Every parameter of the node, with its description and range (also for --help)."""
        d = ParameterDescriptor
        node.declare_parameter("channels", DEFAULT_CHANNELS, d(
            description="measurement channels to analyse", read_only=True))
        for name, default, text, low, high in (
                ("window", 2.0, "analysis window [s]", 0.05, 120.0),
                ("update_period", 0.5, "sample time between updates [s]", 0.01, 120.0),
                ("sample_rate", 1000.0, "expected sample rate [Hz]", 10.0, 20000.0),
                ("noise_floor", 1e-7, "RMS below which a channel is 'quiet' [channel units]",
                 0.0, 1.0),
                ("growth_threshold", 0.2, "envelope growth rate separating decaying/steady/"
                 "growing [1/s]", 0.0, 100.0)):
            node.declare_parameter(name, default, d(description=text, read_only=True,
                                                    floating_point_range=[FloatingPointRange(
                                                        from_value=low, to_value=high, step=0.0)]))
        defaults = PointSettings()
        node.declare_parameter("input", "samples", d(
            description="samples: blade/measurements (one JointState per sample); blocks: "
                        "blade/measurement_blocks (blocks of samples, for fast runs)",
            read_only=True))
        node.declare_parameter("follow_programme", False, d(
            description="hold each sample until the programme's horizon on "
                        "excitation/programme has passed it, so that every point mark is in "
                        "before the samples it cuts: live = offline whatever the delivery "
                        "order (campaign runs set it)", read_only=True))
        node.declare_parameter("point_analysis", True, d(
            description="analyse each airspeed plateau (modes, LCO, flutter prediction)",
            read_only=True))
        node.declare_parameter("reference_channel", defaults.reference, d(
            description="channel whose growth, spectrum and class decide a point's motion",
            read_only=True))
        node.declare_parameter("modal_method", defaults.modal_method, d(
            description="free-decay identification: mp (matrix pencil) or era", read_only=True))
        for name, default, text, low, high in (
                ("min_dwell", defaults.min_dwell, "shortest airspeed plateau analysed [s]",
                 0.1, 3600.0),
                ("airspeed_tolerance", defaults.airspeed_tolerance,
                 "airspeed change that ends a plateau [m/s]", 1e-6, 10.0),
                ("max_frequency", defaults.max_frequency, "highest mode identified [Hz]",
                 1.0, 500.0),
                ("lco_window", defaults.lco_window, "latest part of a point used for LCO "
                 "metrics [s]", 0.5, 600.0),
                ("flutter_margin", defaults.flutter_margin, "alarm when a predicted flutter "
                 "speed < U (1 + margin)", 0.0, 10.0),
                ("min_damping", defaults.min_damping, "alarm when the critical mode's ζ falls "
                 "below", 0.0, 1.0),
                ("air_density", defaults.air_density, "air density for dynamic pressure "
                 "[kg/m^3]", 0.1, 2.0)):
            node.declare_parameter(name, default, d(description=text, read_only=True,
                                                    floating_point_range=[FloatingPointRange(
                                                        from_value=low, to_value=high, step=0.0)]))

    def __init__(self, **kwargs: object) -> None:
        super().__init__("analyzer", **kwargs)
        self.declare_node_parameters(self)
        p = lambda n: self.get_parameter(n).value  # noqa: E731
        self.channels = list(p("channels"))
        self.point_settings = PointSettings(
            channels=tuple(self.channels), reference=p("reference_channel"),
            modal_method=p("modal_method"), min_dwell=p("min_dwell"),
            airspeed_tolerance=p("airspeed_tolerance"), max_frequency=p("max_frequency"),
            lco_window=p("lco_window"), flutter_margin=p("flutter_margin"),
            min_damping=p("min_damping"), air_density=p("air_density"),
            noise_floor=p("noise_floor"))
        self.update_period = p("update_period")
        self.stream_settings = StreamSettings(
            sample_rate=p("sample_rate"), window=p("window"), update_period=self.update_period,
            growth_threshold=p("growth_threshold"), point_analysis=bool(p("point_analysis")),
            points=self.point_settings)
        self.stream = StreamAnalyzer(self.stream_settings)
        self._index: dict[str, int] | None = None
        self._last_stamp = -float("inf")
        self._close_at: float | None = None
        self.stream_closed = False
        self.received = 0
        self.rejected = 0
        self.points_published = 0
        self.updates_published = 0          # /analysis/metrics messages, over all resets
        self.resets = 0
        self.latest: dict[str, dict[str, str]] = {}
        self.pub_metrics = self.create_publisher(DiagnosticArray, itf.METRICS, itf.STATUS_QOS)
        self.pub_psd = self.create_publisher(Float64MultiArray, itf.PSD, itf.STATUS_QOS)
        self.pub_points = self.create_publisher(DiagnosticArray, itf.POINTS, itf.RESULT_QOS)
        self.pub_flutter = self.create_publisher(DiagnosticArray, itf.FLUTTER, itf.RESULT_QOS)
        self.receipts = itf.Receipts(self)     # what it has taken: the rig's flow control
        self.point_analysis = bool(p("point_analysis"))
        # (the horizon comes with the programme marks, which only point analysis reads)
        self.follow_programme = bool(p("follow_programme")) and self.point_analysis
        self._held: deque[tuple[float, list[str], list[float]]] = deque()
        self._held_overflow = False
        self._programme_horizon_ns = -1
        self._queue: deque[TestPoint] = deque()
        self._running: Future | None = None
        self._idle = threading.Event()
        self._idle.set()
        self._lock = threading.Lock()
        self._worker: ProcessPoolExecutor | None = None
        if self.point_analysis:
            # "spawn": never fork a process that runs DDS threads. One BLAS thread in the
            # worker: a multi-threaded SVD would take every core from the nodes meanwhile.
            with one_thread_in_children(BLAS_THREAD_VARIABLES):
                self._worker = ProcessPoolExecutor(
                    max_workers=1, initializer=_worker_init, initargs=(os.getpid(),),
                    mp_context=multiprocessing.get_context("spawn"))
                # start it now (no time limit: a slow, busy machine takes long to spawn and
                # import; a worker that cannot start raises BrokenProcessPool)
                self._worker.submit(_worker_ready).result()
        if p("input") not in ("samples", "blocks"):
            raise ValueError(f"input={p('input')!r}: choose samples or blocks")
        if p("input") == "blocks":
            self.create_subscription(Float64MultiArray, itf.MEASUREMENT_BLOCKS, self._on_block,
                                     itf.BLOCK_QOS)
        else:
            self.create_subscription(JointState, itf.MEASUREMENTS, self._on_sample,
                                     itf.MEASUREMENT_QOS)
        if self.point_analysis:
            self.create_subscription(DiagnosticArray, itf.PROGRAMME_STATUS, self._on_programme,
                                     itf.PROGRAMME_QOS)
        self.create_subscription(DiagnosticArray, itf.EVENTS, self._on_event, itf.EVENT_QOS)
        self.get_logger().info(
            f"analysing {', '.join(self.channels)} from "
            f"{self.resolve_topic_name(itf.MEASUREMENT_BLOCKS if p('input') == 'blocks' else itf.MEASUREMENTS)}: "
            f"{p('window'):g} s windows every {self.update_period:g} s"
            + (", per test point" if self.point_analysis else ""))

    @property
    def point_results(self) -> list[PointResult]:
        """The points analysed and published so far (in order)."""
        return self.stream.results

    @property
    def flutter_summary(self) -> FlutterSummary | None:
        return self.stream.summary

    def _reset(self, stamp: float) -> None:
        """Simulated time went backwards: start afresh (the old run's windows, points and
        predictions are dropped, never mixed with the new run's)."""
        self.resets += 1
        self.get_logger().warning(f"simulated time jumped back from {self._last_stamp:.6f} s to "
                                  f"{stamp:.6f} s: the analysis starts afresh")
        with self._lock:
            self._queue.clear()
            self.stream = StreamAnalyzer(self.stream_settings)
        self._index = None
        self._close_at = None
        self.stream_closed = False
        self.received = 0
        self.latest = {}
        self.receipts.reset()

    def _on_event(self, msg: DiagnosticArray) -> None:
        """The rig's "finished" event ends the stream at its sample."""
        for status in msg.status:
            if status.name == itf.EVENT_NAMES["finished"]:
                keys = {kv.key: kv.value for kv in status.values}
                if keys.get("samples") == "0":      # a run that ended before its first sample
                    self.close_at(-math.inf)
                else:
                    self.close_at(itf.ns_to_seconds(itf.stamp_to_ns(msg.header.stamp)))

    def close_at(self, stamp: float) -> None:
        """Close the point in progress once the sample stamped ``stamp`` [s] is in (now, if it
        is already)."""
        if self.stream_closed:
            return
        self._close_at = stamp
        if self._last_stamp >= stamp:
            self._close_stream()

    def _close_stream(self) -> None:
        self.stream_closed = True
        self._close_at = None
        self.close_point()
        self._publish_stream_end()

    def _publish_stream_end(self) -> None:
        """The stream has ended (the rig's "finished" event): on ``/analysis/metrics`` a
        status ``blade_analysis: stream end`` with what was received, missing and published,
        and the points still to be analysed (``pending``); again after each of those is
        published, so a listener knows when the analysis of a run is complete."""
        with self._lock:
            pending = len(self._queue) + (self._running is not None)
        status = DiagnosticStatus(level=DiagnosticStatus.OK, name=STREAM_END,
                                  hardware_id="analyzer",
                                  message="analysis complete" if not pending
                                  else f"{pending} point(s) still to analyse")
        status.values = [KeyValue(key=k, value=str(v)) for k, v in (
            ("received", self.received), ("missing", self.stream.rolling.gaps),
            ("points_published", self.points_published), ("pending", pending))]
        array = DiagnosticArray(status=[status])
        itf.seconds_to_stamp(max(self._last_stamp, 0.0), array.header.stamp)
        array.header.frame_id = itf.FRAME_ID
        self.pub_metrics.publish(array)

    def _reject(self, what: str, why: object) -> None:
        """A malformed message: dropped, counted, logged (at most every 5 s)."""
        self.rejected += 1
        self.get_logger().warning(f"dropped a malformed {what} ({self.rejected} so far): {why}",
                                  throttle_duration_sec=5.0)

    def _on_sample(self, msg: JointState) -> None:
        self.receipts.heard(itf.stamp_to_ns(msg.header.stamp))
        names = list(msg.name)
        row = np.array([[itf.stamp_to_seconds(msg.header.stamp), *msg.position]], dtype=float)
        try:
            wire.check_samples(names, row)
        except ValueError as exc:
            self._reject("sample", exc)
            return
        self._ingest(float(row[0, 0]), names, row[0, 1:].tolist())

    def _on_block(self, msg: Float64MultiArray) -> None:
        try:
            names, rows = wire.block_rows(msg)
            wire.check_samples(names, rows)
        except ValueError as exc:
            self._reject("measurement block", exc)
            return
        if rows.shape[0]:
            self.receipts.heard(itf.seconds_to_ns(float(rows[-1, 0])))
        for row in rows.tolist():
            self._ingest(row[0], names, row[1:])

    def _ingest(self, stamp: float, names: list[str], position: list[float]) -> None:
        """A valid sample: analysed now, or held until the programme horizon passes it."""
        if not self.follow_programme:
            self._add(stamp, names, position)
            return
        self._held.append((stamp, names, position))
        self._release()

    def _release(self) -> None:
        held = self._held
        while held and (held[0][0] * 1e9 < self._programme_horizon_ns
                        or len(held) > MAX_HELD_SAMPLES):
            if len(held) > MAX_HELD_SAMPLES and not self._held_overflow:
                self._held_overflow = True
                self.get_logger().warning(
                    f"no programme horizon beyond t = {self._programme_horizon_ns * 1e-9:.3f} s "
                    f"for {MAX_HELD_SAMPLES} samples: analysing without it")
            self._add(*held.popleft())

    def _add(self, stamp: float, names: list[str], position: list[float]) -> None:
        """One sample, from either input (the same code path, so the same numbers)."""
        if stamp < self._last_stamp:
            self._reset(stamp)
        self._last_stamp = stamp
        self.received += 1
        if self._index is None or len(self._index) != len(names):
            self._index = {name: i for i, name in enumerate(names)}
            missing = [c for c in self.channels if c not in self._index]
            if missing:
                self.get_logger().error(f"channels {missing} are not in the measurements")
        with self._lock:
            step = self.stream.add(stamp, names, position)
        if step.update is not None:
            self._publish(step.update)
        for point in step.points:
            self._submit(point)
        if self._close_at is not None and stamp >= self._close_at:
            self._close_stream()

    def _on_programme(self, msg: DiagnosticArray) -> None:
        """A programme point starts: its mark splits the stream (see PointSegmenter)."""
        for status in msg.status:
            try:
                item = wire.decode_programme_status(status)
            except ValueError as exc:
                horizon = any(kv.key == "horizon_ns" for kv in status.values)
                self._reject("programme horizon" if horizon else "programme status", exc)
                continue
            if isinstance(item, wire.ProgrammeHorizon):
                self._programme_horizon_ns = max(self._programme_horizon_ns, item.horizon_ns)
                self._release()
                continue
            with self._lock:
                closed = self.stream.mark(item.time, item.index)
            for point in closed:
                self._submit(point)

    def close_point(self) -> None:
        """Analyse the point in progress now (end of a run: the stream has stopped)."""
        with self._lock:
            closed = self.stream.close()
        for point in closed:
            self._submit(point)

    def wait_for_points(self, timeout: float | None = None) -> bool:
        """Block until every submitted point is analysed and published (False on timeout)."""
        return self._idle.wait(timeout)

    def _submit(self, point: TestPoint) -> None:
        with self._lock:
            self._queue.append(point)
            self._idle.clear()
            self._kick()

    def _kick(self) -> None:
        """Start the next queued point if none is running (call with the lock held)."""
        if self._running is not None or self._worker is None:
            return
        if not self._queue:
            self._idle.set()
            return
        point = self._queue.popleft()
        try:
            future = self._worker.submit(analyze_and_predict, point, self.point_settings,
                                         list(self.point_results))
        except RuntimeError as exc:   # the pool is shutting down
            self.get_logger().debug(f"point {point.index} not analysed: {exc}")
            self._queue.clear()
            self._idle.set()
            return
        self._running = future
        generation = self.resets

        def done(finished: Future) -> None:
            self._done(point, finished, generation)

        future.add_done_callback(done)

    def _done(self, point: TestPoint, future: Future, generation: int) -> None:
        try:
            result, summary = future.result()
        except Exception as exc:  # noqa: BLE001 - a bad point must not take the node down
            result = None
            self.get_logger().error(f"point {point.index} at U = {point.airspeed:g} m/s: "
                                    f"analysis failed: {exc}")
        if generation != self.resets:
            result = None                     # a point of the run before a reset
        if result is not None:
            with self._lock:
                self.stream.record(result, summary)
            try:
                self._publish_point(result, summary, float(point.times[-1]))
            except Exception as exc:  # noqa: BLE001 - e.g. the context shut down meanwhile
                self.get_logger().debug(f"point {point.index} not published: {exc}")
        with self._lock:
            self._running = None
            self._kick()
        if self.stream_closed and generation == self.resets:
            try:
                self._publish_stream_end()
            except Exception as exc:  # noqa: BLE001 - e.g. the context shut down meanwhile
                self.get_logger().debug(f"stream end not published: {exc}")

    def _publish_point(self, result: PointResult, summary: FlutterSummary, stamp: float
                       ) -> None:
        self.pub_points.publish(point_message(result, stamp))
        self.pub_flutter.publish(flutter_message(summary, stamp))
        self.points_published += 1
        if summary.alarm:
            self.get_logger().warning(f"flutter alarm at U = {result.airspeed:g} m/s: "
                                      f"{'; '.join(summary.alarm)}")

    def release(self) -> None:
        """End the analysis worker (the points queued are dropped); idempotent."""
        if self._worker is not None:
            with self._lock:
                self._queue.clear()
            self._worker.shutdown(wait=True, cancel_futures=True)
            self._worker = None

    def destroy_node(self) -> None:
        self.release()
        super().destroy_node()

    def _publish(self, update: MetricsUpdate) -> None:
        stamp, metrics, freq, psds = update.stamp, update.metrics, update.frequency, update.psds
        array = DiagnosticArray()
        itf.seconds_to_stamp(stamp, array.header.stamp)
        array.header.frame_id = itf.FRAME_ID
        stream = DiagnosticStatus(level=DiagnosticStatus.OK if update.missing == 0
                                  else DiagnosticStatus.WARN,
                                  name="blade_analysis: stream", hardware_id="analyzer",
                                  message=f"{update.received} samples, "
                                          f"{update.missing} missing")
        stream.values = [KeyValue(key="received", value=str(update.received)),
                         KeyValue(key="missing", value=str(update.missing))]
        array.status.append(stream)
        for m in metrics:
            level = DiagnosticStatus.WARN if m.state == "growing" else DiagnosticStatus.OK
            status = DiagnosticStatus(level=level, name=f"blade_analysis: {m.channel}",
                                      hardware_id="analyzer", message=m.state)
            keys = format_metrics(m, self.stream.rolling)
            status.values = [KeyValue(key=k, value=v) for k, v in keys.items()]
            array.status.append(status)
            self.latest[m.channel] = keys
        self.pub_metrics.publish(array)
        self.updates_published += 1
        if psds:
            rows = ["frequency_hz", *psds.keys()]
            msg = Float64MultiArray()
            msg.layout.dim = [MultiArrayDimension(label="rows:" + "|".join(rows), size=len(rows),
                                                  stride=len(rows) * freq.size),
                              MultiArrayDimension(label="bins", size=freq.size, stride=freq.size)]
            msg.data = [float(v) for v in freq] + [float(v) for psd in psds.values() for v in psd]
            self.pub_psd.publish(msg)


def _worker_init(parent: int) -> None:
    """Worker initialiser: Ctrl-C goes to the node, which shuts the worker down in order; and
    the worker ends with its parent, also one killed while the worker was still starting (a
    killed node or campaign leaves no worker behind)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    exit_with_parent(parent)


def _worker_ready() -> None:
    """The first task: the worker has started and run its initialiser."""


def main(args: list[str] | None = None) -> int:
    """``ros2 run blade_analysis analyzer`` / ``blade-analyzer``."""
    return itf.run_node(AnalyzerNode, args, sim_time=True, package="blade_analysis",
                        executable="analyzer")


if __name__ == "__main__":
    raise SystemExit(main())
