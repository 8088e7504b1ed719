"""Hypothesis fuzzing of every subscribed message type of every node (issue 17): no message kills
a node. Each node's subscription callbacks get random messages of their own type (built from
the message definitions, with the rig's own vocabulary of names and keys mixed in, and NaN,
inf, huge and negative numbers); a raw subscription (the recorder's) gets random bytes. No
callback may raise, and afterwards the rig still runs, the analyzer still analyses and the
recorder still records, over DDS.

The callbacks are called directly (the same functions the executor calls for a message that
arrived): thousands of messages in seconds, without depending on DDS delivery.
"""

from __future__ import annotations

import importlib
import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from blade_analysis.ros.analyzer import AnalyzerNode
from blade_analysis.ros.recorder import RecorderNode
from blade_tunnel.campaign import parse_campaign
from blade_tunnel.ros.campaign import CampaignMonitor
from blade_excitation.ros.excitation import ExcitationNode
from blade_sim import interface as itf
from blade_sim.ros.simulator import SimulatorNode

pytestmark = pytest.mark.timeout(300)

#: Names and keys the nodes look for: random text alone would rarely get past the first check.
VOCABULARY = ["", "x", "time", "point", "stamp_ns", "modes", "airspeed", "status", "message",
              itf.BLOCK_TIME, itf.PROGRAMME_STATUS_NAME, itf.AIRSPEED_JOINT, itf.CAM_JOINT,
              itf.TABLE_JOINT, itf.PLUCK_JOINT, itf.STOP_JOINT, itf.SETTING_ANGLE_JOINT,
              itf.HORIZON_JOINT, "tip_twist", "root_pitch", "tip_flap", "tip_lag",
              *itf.EVENT_NAMES.values(), "blade_sim: safety", "blade_sim: finished", "mode_1_frequency_hz",
              "mode_1_damping_ratio", "critical_frequency_hz", "nan", "1e300", "-1", "3"]
NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True),
                    st.sampled_from([0.0, -0.0, 1e300, -1e300, 1e-300, 1e6, 1e15, 0.001, 5.0,
                                     math.nan, math.inf, -math.inf]))
TEXT = st.one_of(st.sampled_from(VOCABULARY), st.text(max_size=12),
                 st.lists(st.sampled_from(VOCABULARY[:12]), max_size=4).map("|".join))
INTEGER_RANGES = {"int8": (-2**7, 2**7 - 1), "uint8": (0, 2**8 - 1), "int16": (-2**15, 2**15 - 1),
                  "uint16": (0, 2**16 - 1), "int32": (-2**31, 2**31 - 1),
                  "uint32": (0, 2**32 - 1), "int64": (-2**63, 2**63 - 1),
                  "uint64": (0, 2**64 - 1), "octet": (0, 255), "char": (0, 255)}


def _edges(low: int, high: int) -> st.SearchStrategy[int]:
    return st.one_of(st.integers(low, high), st.sampled_from([low, high, 0, min(high, 1),
                                                              min(high, 3), min(high, 100)]))


def _field(kind: str) -> st.SearchStrategy:
    """A strategy for one field type as rosidl names it (``double``, ``sequence<string>``,
    ``builtin_interfaces/Time``, ``double[36]``)."""
    if kind.startswith("sequence<"):
        inner = kind[len("sequence<"):-1].split(",")[0]
        return st.lists(_field(inner), max_size=24)
    if kind.endswith("]"):
        inner, size = kind[:-1].split("[")
        return st.lists(_field(inner), min_size=int(size), max_size=int(size))
    if kind in ("double", "float"):
        return NUMBERS if kind == "double" else st.floats(width=32, allow_nan=True)
    if kind == "boolean":
        return st.booleans()
    if kind in INTEGER_RANGES:
        return _edges(*INTEGER_RANGES[kind])
    if kind in ("string", "wstring") or kind.startswith("string<"):
        return TEXT
    package, name = kind.replace("/msg/", "/").split("/")
    return message_strategy(getattr(importlib.import_module(f"{package}.msg"), name))


def message_strategy(msg_class: type) -> st.SearchStrategy:
    """Random instances of a ROS message class, from its field definitions."""
    fields = msg_class.get_fields_and_field_types()

    def build(**values: object) -> object:
        msg = msg_class()
        for name, value in values.items():
            if isinstance(value, bytes):
                value = list(value)
            setattr(msg, name, value)
        return msg

    return st.deferred(lambda: st.builds(build, **{n: _field(t) for n, t in fields.items()}))


@st.composite
def measurement_blocks(draw: st.DrawFn) -> object:
    """Blocks whose layout is right (or nearly), so that the values and stamps get tested:
    stamps NaN, 1e300, repeated, backwards; values NaN and inf; a column count one off."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    names = draw(st.lists(st.sampled_from(["tip_twist", "root_pitch", "tip_flap", "tip_lag",
                                           "airspeed", "cam_pitch", ""]), max_size=5))
    columns = len(names) + 1
    rows = draw(st.integers(0, 6))
    start = draw(st.one_of(st.floats(0.0, 100.0), NUMBERS))
    stamps = [start + k * draw(st.sampled_from([0.001, 0.0, -0.001, 1e300, math.nan]))
              for k in range(rows)]
    values = draw(st.lists(NUMBERS | st.floats(-0.1, 0.1), min_size=rows * len(names),
                           max_size=rows * len(names)))
    data = []
    for k in range(rows):
        data += [stamps[k], *values[k * len(names):(k + 1) * len(names)]]
    size_error = draw(st.sampled_from([0, 0, 0, 1, -1]))
    msg = Float64MultiArray(data=data)
    msg.layout.dim = [MultiArrayDimension(label="samples", size=max(0, rows + size_error),
                                          stride=rows * columns),
                      MultiArrayDimension(label="|".join([itf.BLOCK_TIME, *names]),
                                          size=columns, stride=columns)]
    return msg


def _fuzz(node: object, examples: int) -> dict[str, int]:
    """Every subscription callback of ``node`` against random messages of its type; returns
    how many messages each topic got. A callback that raises fails the test (with the
    message hypothesis shrank it to)."""
    tried: dict[str, int] = {}
    for sub in list(node.subscriptions):   # type: ignore[attr-defined]
        topic = sub.topic_name
        if topic in ("/parameter_events",):
            continue
        strategy = st.binary(max_size=512) if sub.raw else message_strategy(sub.msg_type)
        if sub.msg_type.__name__ == "Float64MultiArray":
            blocks = measurement_blocks()
            if sub.raw:       # the recorder gets the serialized bytes, as DDS delivers them
                from rclpy.serialization import serialize_message

                blocks = blocks.map(serialize_message)
            strategy = st.one_of(strategy, blocks)
        if sub.msg_type.__name__ == "Clock":       # /clock, or a namespace's /samples/clock
            # rclpy's own time source: it raises for a negative time (rclpy.time.Time), which
            # the nodes' spin loop (run_node, the harness) logs and skips; here the readings
            # it accepts, with their leaps back and forth (a second /clock source)
            strategy = strategy.filter(lambda m: m.clock.sec >= 0)
        tried[topic] = _feed(sub.callback, strategy, examples)
    return tried


def _feed(callback: object, strategy: st.SearchStrategy, examples: int) -> int:
    count = [0]

    @settings(max_examples=examples, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    @given(strategy)
    def feed(message: object) -> None:
        count[0] += 1
        callback(message)  # type: ignore[operator]

    feed()
    return count[0]


CAMPAIGN = """\
campaign: fuzzed
blade: model_II
points:
  - airspeeds: [12]
    dwell: 2
"""


def test_no_message_kills_a_node(ros, tmp_path):
    sim = ros.add(SimulatorNode, airspeed=12.0, rate_factor=4.0)
    analyzer = ros.add(AnalyzerNode, use_sim_time=True, update_period=0.25, window=0.5,
                       input="blocks")
    per_sample = ros.add(AnalyzerNode, namespace="/samples", use_sim_time=True,
                         update_period=0.25, window=0.5, input="samples")
    excitation = ros.add(ExcitationNode, use_sim_time=True, type="sine", amplitude=0.01,
                         frequency=5.0)
    recorder = ros.add(RecorderNode, use_sim_time=True, output=str(tmp_path / "bag"),
                       topics=[itf.MEASUREMENT_BLOCKS, itf.EVENTS], parameter_nodes=[""])
    monitor = ros.add(lambda **kw: CampaignMonitor(parse_campaign(CAMPAIGN), lambda _l: None,
                                                   **kw), use_sim_time=True)
    assert ros.spin_until(lambda: recorder.count(itf.MEASUREMENT_BLOCKS) > 3, 60)
    tried = {}
    for node in (sim, analyzer, per_sample, excitation, recorder, monitor):
        tried[node.get_fully_qualified_name()] = _fuzz(node, examples=150)
    assert set(tried["/simulator"]) >= {f"/{itf.EXCITATION_COMMAND}", f"/{itf.AIRSPEED_SETPOINT}"}
    assert set(tried["/analyzer"]) >= {f"/{itf.MEASUREMENT_BLOCKS}", f"/{itf.PROGRAMME_STATUS}"}
    assert f"/samples/{itf.MEASUREMENTS}" in tried["/samples/analyzer"]
    assert "/clock" in tried["/excitation"]
    assert f"/{itf.MEASUREMENT_BLOCKS}" in tried["/recorder"]
    assert all(n >= 100 for t in tried.values() for n in t.values()), tried
    # still up: the rig samples, the analyzer analyses, the recorder records
    before = (sim.samples_published, analyzer.received, recorder.count(itf.MEASUREMENT_BLOCKS))
    ros.wait_for(lambda: sim.samples_published > before[0] + 2000
                 and analyzer.received > before[1] + 1000
                 and recorder.count(itf.MEASUREMENT_BLOCKS) > before[2] + 10,
                 "the nodes to go on sampling, analysing and recording")
    assert ros.callback_errors == 0


def test_a_second_clock_source_does_not_end_the_programme(ros, tmp_path):
    """A /clock reading that leaps to 1e6 s (another node publishing /clock) is ignored with a
    warning: the excitation does not send the programme to its end, and follows its own clock
    on."""
    from rosgraph_msgs.msg import Clock

    programme = tmp_path / "programme.yaml"
    programme.write_text("points:\n  - {airspeed: 10, dwell: 5.0}\n  - {airspeed: 12, dwell: 5.0}\n")
    excitation = ros.add(ExcitationNode, use_sim_time=True, programme_file=str(programme),
                         start_time=0.0, stop_at_end=True, lead_time=1.0)
    probe = ros.probe("clock_source", sim_time=False)
    clock = probe.create_publisher(Clock, "/clock", 10)

    ros.wait_for(lambda: clock.get_subscription_count() >= 1, "the excitation's /clock subscription")

    def tick(seconds: float) -> None:
        """One /clock reading, and a tick of the excitation that judged it."""
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = int(seconds), int(round(seconds % 1 * 1e9))
        clock.publish(msg)
        stamp = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        ros.wait_for(lambda: excitation.get_clock().now().nanoseconds == stamp,
                     f"the excitation's clock to read {seconds:g} s")
        judged = excitation.clock_readings
        ros.wait_for(lambda: excitation.clock_readings > judged or excitation.finished,
                     f"a tick of the excitation at {seconds:g} s")

    for k in range(20):
        tick(0.1 * k)
    assert excitation.schedule is not None and not excitation.finished
    sent = excitation.sent_until_ns
    for _ in range(5):
        tick(1e6)                   # the second source
        tick(2.0)
    assert not excitation.finished and excitation.clock_readings_ignored >= 5
    assert excitation.sent_until_ns <= sent + 2_000_000_000
    for k in range(20, 140):        # the rig's own clock goes on to the programme's end
        tick(0.1 * k)
    ros.wait_for(lambda: excitation.finished, "the programme sent to its end")


def test_the_messages_that_used_to_kill_a_node_are_dropped_and_counted(ros):
    """The cases of issue 17, one by one: each dropped, counted and logged; the nodes go on."""
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    analyzer = ros.add(AnalyzerNode, use_sim_time=True, input="samples")
    blocks = ros.add(AnalyzerNode, namespace="/b", use_sim_time=True, input="blocks")
    monitor = ros.add(lambda **kw: CampaignMonitor(parse_campaign(CAMPAIGN), lambda _l: None,
                                                   **kw), use_sim_time=True)

    def block(stamp: float) -> Float64MultiArray:
        msg = Float64MultiArray(data=[stamp, 0.0, 0.0])
        msg.layout.dim = [MultiArrayDimension(label="samples", size=1, stride=3),
                          MultiArrayDimension(label="time|tip_twist|root_pitch", size=3, stride=3)]
        return msg

    def status(**keys: str) -> DiagnosticArray:
        return DiagnosticArray(status=[DiagnosticStatus(
            name=itf.PROGRAMME_STATUS_NAME, values=[KeyValue(key=k, value=v)
                                                    for k, v in keys.items()])])

    five_names = JointState(name=["tip_twist", "root_pitch", "tip_flap", "tip_lag", "x"],
                            position=[0.0])
    analyzer._on_sample(five_names)
    for stamp in (math.nan, 1e300, -1.0):
        blocks._on_block(block(stamp))
    analyzer._on_programme(status(point="x", time="1.0"))
    analyzer._on_programme(status(point="1", time="abc"))
    assert analyzer.rejected == 3 and blocks.rejected == 3
    monitor._on_programme(status(point="x", time="1.0"))
    monitor._on_point(DiagnosticArray(status=[DiagnosticStatus(
        name="analysis: point", values=[KeyValue(key="modes", value="3")])]))
    blocks._on_block(block(0.001))                       # a good one still goes in
    assert blocks.received == 1


@pytest.mark.parametrize("node,parameter,value", [
    ("recorder", "discovery_period", 0.0), ("recorder", "discovery_period", -1.0),
    ("replay", "rate_factor", -1.0), ("excitation", "start", 1e308),
    ("excitation", "max_clock_jump", 0.0), ("recorder", "chunk_duration", 0.0)])
def test_out_of_range_parameters_are_refused_at_start(ros, tmp_path, node, parameter, value):
    """The values issue 17 found accepted (a recorder spinning a core, a replay running for
    ever, NaN segments): refused by the declared range, naming the parameter (run_node turns
    it into one line and exit status 2)."""
    from rclpy.exceptions import InvalidParameterValueException

    from blade_analysis.ros.replay import ReplayNode

    nodes = {"recorder": (RecorderNode, {"output": str(tmp_path / "bag")}),
             "replay": (ReplayNode, {"bag": str(tmp_path)}),
             "excitation": (ExcitationNode, {})}
    cls, extra = nodes[node]
    with pytest.raises(InvalidParameterValueException, match=parameter):
        ros.add(cls, **extra, **{parameter: value})
