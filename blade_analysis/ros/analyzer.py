"""The ``analyzer`` node: the signal analyzer of the rig, live on the measurement stream.

It buffers the last ``window`` seconds of each chosen channel and, at every sample whose stamp is
a multiple of ``update_period`` (driven by the message stamps, not by a timer, so the same
samples give the same numbers live and offline, whenever either starts), publishes per-channel metrics as
``diagnostic_msgs/DiagnosticArray`` on ``/analysis/metrics`` and the Welch PSDs as
``std_msgs/Float64MultiArray`` on ``/analysis/psd``. The algorithms live in
:mod:`blade_analysis.rolling`. Keys: msg_docs/topics/analysis_metrics.md.
"""

from __future__ import annotations

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from blade_sim.ros import interfaces as itf

from ..rolling import RollingAnalyzer, format_metrics

__all__ = ["AnalyzerNode", "main"]

DEFAULT_CHANNELS = ["root_pitch", "tip_twist", "tip_flap", "tip_lag"]


class AnalyzerNode(Node):
    """Rolling-window metrics of the measured channels."""

    def __init__(self, **kwargs: object) -> None:
        super().__init__("analyzer", **kwargs)
        d = ParameterDescriptor
        self.declare_parameter("channels", DEFAULT_CHANNELS, d(
            description="measurement channels to analyse", read_only=True))
        for name, default, text, low, high in (
                ("window", 2.0, "analysis window [s]", 0.05, 120.0),
                ("update_period", 0.5, "sample time between updates [s]", 0.01, 120.0),
                ("sample_rate", 1000.0, "expected sample rate [Hz]", 10.0, 20000.0),
                ("noise_floor", 1e-7, "RMS below which a channel is 'quiet' [channel units]",
                 0.0, 1.0),
                ("growth_threshold", 0.2, "envelope growth rate separating decaying/steady/"
                 "growing [1/s]", 0.0, 100.0)):
            self.declare_parameter(name, default, d(description=text, read_only=True,
                                                    floating_point_range=[FloatingPointRange(
                                                        from_value=low, to_value=high, step=0.0)]))
        p = lambda n: self.get_parameter(n).value  # noqa: E731
        self.channels = list(p("channels"))
        self.update_period = p("update_period")
        self.analyzer = RollingAnalyzer(self.channels, p("sample_rate"), p("window"),
                                        noise_floor={c: p("noise_floor") for c in self.channels},
                                        growth_threshold=p("growth_threshold"))
        self._index: dict[str, int] | None = None
        self.latest: dict[str, dict[str, str]] = {}
        self.pub_metrics = self.create_publisher(DiagnosticArray, itf.METRICS, itf.STATUS_QOS)
        self.pub_psd = self.create_publisher(Float64MultiArray, itf.PSD, itf.STATUS_QOS)
        self.create_subscription(JointState, itf.MEASUREMENTS, self._on_sample, itf.MEASUREMENT_QOS)

    def _on_sample(self, msg: JointState) -> None:
        if self._index is None or len(self._index) != len(msg.name):
            self._index = {name: i for i, name in enumerate(msg.name)}
            missing = [c for c in self.channels if c not in self._index]
            if missing:
                self.get_logger().error(f"channels {missing} are not in {itf.MEASUREMENTS}")
        stamp = itf.stamp_to_seconds(msg.header.stamp)
        values = {c: msg.position[i] for c, i in self._index.items() if c in self.channels}
        self.analyzer.add(stamp, values)
        if self.analyzer.update_due(stamp, self.update_period) and self.analyzer.full:
            self._publish(stamp)

    def _publish(self, stamp: float) -> None:
        metrics, freq, psds = self.analyzer.compute()
        array = DiagnosticArray()
        itf.seconds_to_stamp(stamp, array.header.stamp)
        array.header.frame_id = itf.FRAME_ID
        stream = DiagnosticStatus(level=DiagnosticStatus.OK if self.analyzer.gaps == 0
                                  else DiagnosticStatus.WARN,
                                  name="blade_analysis: stream", hardware_id="analyzer",
                                  message=f"{self.analyzer.received} samples, "
                                          f"{self.analyzer.gaps} missing")
        stream.values = [KeyValue(key="received", value=str(self.analyzer.received)),
                         KeyValue(key="missing", value=str(self.analyzer.gaps))]
        array.status.append(stream)
        for m in metrics:
            level = DiagnosticStatus.WARN if m.state == "growing" else DiagnosticStatus.OK
            status = DiagnosticStatus(level=level, name=f"blade_analysis: {m.channel}",
                                      hardware_id="analyzer", message=m.state)
            keys = format_metrics(m, self.analyzer)
            status.values = [KeyValue(key=k, value=v) for k, v in keys.items()]
            array.status.append(status)
            self.latest[m.channel] = keys
        self.pub_metrics.publish(array)
        if psds:
            rows = ["frequency_hz", *psds.keys()]
            msg = Float64MultiArray()
            msg.layout.dim = [MultiArrayDimension(label="rows:" + "|".join(rows), size=len(rows),
                                                  stride=len(rows) * freq.size),
                              MultiArrayDimension(label="bins", size=freq.size, stride=freq.size)]
            msg.data = [float(v) for v in freq] + [float(v) for psd in psds.values() for v in psd]
            self.pub_psd.publish(msg)


def main(args: list[str] | None = None) -> int:
    """``ros2 run blade_analysis analyzer`` / ``blade-analyzer``."""
    return itf.run_node(AnalyzerNode, args, sim_time=True)


if __name__ == "__main__":
    raise SystemExit(main())
