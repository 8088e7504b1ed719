"""The names shared by the nodes and the cores of all three packages, pure (no rclpy).

One place for what crosses a package boundary: topic names, the frame, the command joints of
``/excitation/command``, the measured channels, the names and keys of the statuses on
``/blade/events`` and ``/excitation/programme``, the measurement-block layout and the stamp
arithmetic. The ROS side (QoS profiles, message builders, ``run_node``) is
:mod:`blade_sim.ros.interfaces`, which re-exports all of this. Documented in msg_docs/ (one page
per topic); change both together.

Stamps are integer nanoseconds on the wire (``builtin_interfaces/Time``) and here; the sample k
of a rig sampling at f_s has the time k / f_s [s] and the stamp round(k / f_s · 10⁹) ns
(:func:`sample_stamp_ns`).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "FRAME_ID", "MEASUREMENTS", "MEASUREMENT_BLOCKS", "EVENTS", "AIRSPEED", "AIRSPEED_SETPOINT",
    "EXCITATION_COMMAND", "PROGRAMME_STATUS", "METRICS", "PSD", "POINTS", "FLUTTER", "CLOCK",
    "RECORDER_STATUS", "RECEIPTS", "rig_clock",
    "TOPICS", "matches_topic", "CAM_JOINT", "TABLE_JOINT", "PLUCK_JOINT", "AIRSPEED_JOINT", "SETTING_ANGLE_JOINT",
    "STOP_JOINT", "HORIZON_JOINT", "TRAJECTORY_JOINTS", "EVENT_JOINTS", "COMMAND_JOINTS",
    "RIG_CHANNELS", "DEFAULT_ANALYSIS_CHANNELS", "EVENT_NAMES", "PROGRAMME_STATUS_NAME",
    "STREAM_END_NAME",
    "BLOCK_TIME", "MAX_SAMPLE_TIME", "ns_seconds", "seconds_to_ns", "ns_to_seconds",
    "sample_stamp_ns", "stamps_to_seconds", "first_sample_at_or_after", "last_sample_at_or_before",
]

FRAME_ID = "blade_root"

# ---------------------------------------------------------------------------------- topics
# Relative names: they resolve in the node's namespace, so `-r __ns:=/rig1` moves a whole rig.
# /clock is absolute, as ROS time sources expect it; a node of this suite started in a
# namespace remaps it to the namespace's own clock (`rig_clock`: /rig1/clock) unless told
# otherwise (msg_docs/README.md). In a bag the names are recorded resolved (/blade/measurements, or
# /rig1/blade/measurements); the offline readers find a relative name in any one namespace.
MEASUREMENTS = "blade/measurements"              # sensor_msgs/JointState, one per sample
MEASUREMENT_BLOCKS = "blade/measurement_blocks"  # std_msgs/Float64MultiArray, fixed-size blocks
EVENTS = "blade/events"                          # diagnostic_msgs/DiagnosticArray (rig events)
AIRSPEED = "tunnel/airspeed"                     # std_msgs/Float64, per tick
AIRSPEED_SETPOINT = "tunnel/airspeed_setpoint"   # std_msgs/Float64 (unstamped: applied at once)
EXCITATION_COMMAND = "excitation/command"        # trajectory_msgs/JointTrajectory (stamped)
PROGRAMME_STATUS = "excitation/programme"        # diagnostic_msgs/DiagnosticArray
METRICS = "analysis/metrics"                     # diagnostic_msgs/DiagnosticArray
PSD = "analysis/psd"                             # std_msgs/Float64MultiArray
POINTS = "analysis/points"                       # diagnostic_msgs/DiagnosticArray, per point
FLUTTER = "analysis/flutter"                     # diagnostic_msgs/DiagnosticArray, predictions
CLOCK = "/clock"                                 # rosgraph_msgs/Clock
RECORDER_STATUS = "recorder/status"              # diagnostic_msgs/DiagnosticArray, 2 Hz wall
RECEIPTS = "blade/receipts"                      # std_msgs/Header: a consumer's newest sample
#: Every topic of the rig (the recorder's default selection in a campaign, the docs' index).
TOPICS = (MEASUREMENTS, MEASUREMENT_BLOCKS, EVENTS, AIRSPEED, AIRSPEED_SETPOINT,
          EXCITATION_COMMAND, PROGRAMME_STATUS, METRICS, PSD, POINTS, FLUTTER, CLOCK,
          RECORDER_STATUS, RECEIPTS)


def rig_clock(namespace: str) -> str:
    """The clock topic of a rig in ``namespace``: ``/clock`` in the root namespace, else
    ``<namespace>/clock`` (each namespaced rig has its own simulated time)."""
    namespace = namespace.rstrip("/")
    return f"{namespace}/clock" if namespace else CLOCK


def matches_topic(recorded: str, name: str) -> bool:
    """Whether a recorded (resolved) topic is ``name``: the same absolute name, or a relative
    name of this module in some namespace (``/rig1/blade/measurements`` is
    ``blade/measurements``)."""
    if name.startswith("/"):
        return recorded == name
    return recorded == "/" + name or recorded.endswith("/" + name)


# ----------------------------------------------------- joints of /excitation/command
# Trajectories: points (t, x, ẋ, ẍ), interpolated (blade_sim.commands.CommandBuffer).
CAM_JOINT = "cam_pitch"          # θ(t) of the spring support [rad]
TABLE_JOINT = "table_lateral"    # v_b(t) of the shake table [m]
# Events: each point is one command taking effect at its time; positions[0] is its value.
PLUCK_JOINT = "root_pluck"               # an initial root-pitch disturbance Δφ_r [rad]
AIRSPEED_JOINT = "tunnel_airspeed"       # a tunnel setpoint [m/s]
SETTING_ANGLE_JOINT = "setting_angle"    # the root setting θ₀ [rad]
STOP_JOINT = "rig_stop"                  # end of the run: the tunnel ramps down, then the rig stops
# The schedule horizon: the time of its point is how far ahead the schedule is final (every
# command stamped before it has been sent, in order, on this topic).
HORIZON_JOINT = "schedule_horizon"
TRAJECTORY_JOINTS = (CAM_JOINT, TABLE_JOINT)
EVENT_JOINTS = (PLUCK_JOINT, AIRSPEED_JOINT, SETTING_ANGLE_JOINT, STOP_JOINT)
COMMAND_JOINTS = TRAJECTORY_JOINTS + EVENT_JOINTS + (HORIZON_JOINT,)

# ---------------------------------------------------------------------- measured channels
#: The rig's own channels, after the blade's (blade_sim.system.OUTPUT_CHANNELS and the strain
#: gauges): the cam pitch (RVDT) [rad], the shake-table acceleration (accelerometer) [m/s²] and
#: the tunnel airspeed at the sample [m/s].
RIG_CHANNELS = ("cam_pitch", "table_acceleration", "airspeed")
#: The channels the analyzer analyses unless told otherwise.
DEFAULT_ANALYSIS_CHANNELS = ("root_pitch", "tip_twist", "tip_flap", "tip_lag")

# --------------------------------------------------------- statuses on /blade/events
#: ``DiagnosticStatus.name`` of each kind of rig event (keys: msg_docs/topics/blade_events.md).
EVENT_NAMES = {
    "configuration": "blade_sim: configuration",   # the rig's parameters at its first sample
    "command": "blade_sim: command",               # a stamped or immediate command was applied
    "late_segment": "blade_sim: late segment",     # a trajectory segment arrived after its start
    "ignored": "blade_sim: ignored command",       # a command refused (latched, finished)
    "safety": "blade_sim: safety",                 # the interlock tripped
    "released": "blade_sim: released",             # the interlock latch was released
    "finished": "blade_sim: finished",             # the run ended (rig_stop, or a trip that stops)
}
PROGRAMME_STATUS_NAME = "blade_excitation: programme"
#: The analyzer's end-of-stream status on /analysis/metrics (keys received, missing,
#: points_published, pending; msg_docs/topics/analysis_metrics.md).
STREAM_END_NAME = "blade_analysis: stream end"

# ------------------------------------------------------------ the measurement-block format
#: (encoded and decoded in :mod:`blade_sim.wire`) First column of a block: the sample's stamp [s], rounded to the nanosecond like a header.
BLOCK_TIME = "time"


#: Latest sample time a measurement may carry [s] (11.6 days; beyond it a stamp is refused).
MAX_SAMPLE_TIME = 1e6


# ------------------------------------------------------------------------ stamp arithmetic
def seconds_to_ns(seconds: float) -> int:
    """Seconds → integer nanoseconds, rounded to the nearest (as a header stamp holds it)."""
    return int(round(seconds * 1e9))


def ns_to_seconds(ns: int) -> float:
    """Integer nanoseconds → seconds, recombined as ``sec + nanosec·1e-9`` from the stamp's two
    fields (so that every reader gets the same float)."""
    sec, nsec = divmod(int(ns), 1_000_000_000)
    return sec + nsec * 1e-9


def ns_seconds(seconds: np.ndarray) -> np.ndarray:
    """Seconds rounded to the nanosecond and recombined as :func:`ns_to_seconds` does, so that
    block stamps equal the per-sample header stamps bit for bit."""
    total = np.rint(np.asarray(seconds, dtype=float) * 1e9).astype(np.int64)
    sec, nsec = np.divmod(total, 1_000_000_000)
    return sec.astype(float) + nsec.astype(float) * 1e-9


def stamps_to_seconds(stamps_ns: np.ndarray) -> np.ndarray:
    """Integer-nanosecond stamps → seconds, elementwise as :func:`ns_to_seconds` (the times of
    trajectory points and of samples, the same float for the same stamp everywhere)."""
    sec, nsec = np.divmod(np.asarray(stamps_ns, dtype=np.int64), 1_000_000_000)
    return sec.astype(float) + nsec.astype(float) * 1e-9


def sample_stamp_ns(index: int, sample_rate: float) -> int:
    """Stamp [ns] of sample ``index`` of the grid k / f_s."""
    return seconds_to_ns(index / sample_rate)


def first_sample_at_or_after(stamp_ns: int, sample_rate: float) -> int:
    """The first sample index whose stamp is ≥ ``stamp_ns`` (≥ 0)."""
    k = max(0, math.ceil(stamp_ns * sample_rate / 1e9))
    while k > 0 and sample_stamp_ns(k - 1, sample_rate) >= stamp_ns:
        k -= 1
    while sample_stamp_ns(k, sample_rate) < stamp_ns:
        k += 1
    return k


def last_sample_at_or_before(stamp_ns: int, sample_rate: float) -> int:
    """The last sample index whose stamp is ≤ ``stamp_ns`` (−1 if none)."""
    return first_sample_at_or_after(stamp_ns + 1, sample_rate) - 1
