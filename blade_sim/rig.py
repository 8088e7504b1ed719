"""The rig: blade, root, tunnel and instruments on the sample grid, driven by stamped commands.

Pure (no rclpy): the ``simulator`` node is a thin adapter around a :class:`Rig` (parameters,
message conversion through :mod:`blade_sim.wire`, pacing), and ``blade-tunnel bag rerun`` drives
the same class from a bag.

* :meth:`Rig.schedule` queues a time-stamped :class:`Command` (tunnel setpoint, ramp rate, θ₀,
  pluck, sensor noise, stop) or inserts a :class:`Segment` of the cam or shake-table trajectory.
  A stop ends the run: the cam and the table go to zero, the tunnel ramps to 0 (later plucks
  and positive setpoints are refused), and the run finishes when the tunnel is at rest.
* :meth:`Rig.advance` integrates up to n samples on the grid t_k = k / f_s and applies each
  command at the first sample whose stamp is at or after the command's stamp. A command stamped
  before the current sample (it arrived late) is applied at the current sample and counted as
  late; a segment that starts before the current sample is counted as late too.

Everything a sample depends on is a function of the configuration, the seed and the commands
with their stamps, never of when :meth:`advance` is called or how a run is cut into calls:

* the integrator gives the same samples however the run is cut (:class:`~blade_sim.integrate.
  Integrator`), and a command splits the integration exactly at its sample;
* the tunnel ramps sample by sample in closed form (:class:`~blade_sim.tunnel.Tunnel`);
* the cam and table commands are interpolated from their points only
  (:class:`~blade_sim.commands.CommandBuffer`);
* sensor noise comes from a generator seeded by (seed, sample index // 1024), so sample k gets
  the same noise whatever came before it;
* the tunnel turbulence (optional, :mod:`blade_sim.turbulence`) is filtered sample by sample
  from its own seeded stream, at each period's airspeed; when a run stops short of a chunk (a
  trip) its generator is taken back to the last sample integrated.

Instruments (the paper, "Experiments"): the strain gauges and the tip channels of
:attr:`BladeSystem.output_channels <blade_sim.system.BladeSystem.output_channels>`, the RVDT on
the pitch axis (``root_pitch``, ``cam_pitch``), the shake-table accelerometer
(``table_acceleration``) and the tunnel airspeed. Noise is white and Gaussian, with one standard
deviation per channel class (angles, deflections, strains).

Safety interlock (the paper: "wind speed limited ... due to the large amplitude and safety
concerns"): when a sample exceeds the twist or tip-deflection limit, or the state diverges, the
rig restarts the blade at rest at the last valid sample, holds the cam and the table at zero,
ramps the tunnel to 0 and latches: plucks and the excitation are ignored until a new positive
airspeed setpoint (``on_trip="continue"``), or for good, the run ending once the tunnel is at
rest (``on_trip="stop"``). No NaN or infinite sample is ever produced.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .commands import CommandBuffer, GatedSignal
from .errors import ParameterError, SimulationError
from .excitation import Excitation
from .integrate import DivergenceLimits, Integrator
from .interface import (AIRSPEED_JOINT, CAM_JOINT, PLUCK_JOINT, RIG_CHANNELS,
                        SETTING_ANGLE_JOINT, STOP_JOINT, TABLE_JOINT, TRAJECTORY_JOINTS,
                        first_sample_at_or_after, last_sample_at_or_before, sample_stamp_ns,
                        stamps_to_seconds)
from .params import BladeModel, blade_from_dict, load_blade
from .system import BladeSystem, OperatingPoint
from .tunnel import Tunnel, check_airspeed
from .turbulence import GustGenerator, SampledGust, Turbulence

__all__ = ["Command", "NoiseLevels", "Rig", "RigConfig", "RigEvent", "RigSamples", "Segment",
           "RAMP_RATE", "NOISE", "rig_config_from_parameters", "MAX_SETTING_ANGLE",
           "MAX_PLUCK", "MAX_STAMP_NS", "CAM_LIMIT", "TABLE_LIMIT", "MAX_POINTS", "MAX_PENDING",
           "validate_command"]

FloatArray = NDArray[np.float64]

#: Command kinds that are not joints of /excitation/command (ROS parameters of the simulator).
RAMP_RATE = "airspeed_ramp_rate"
NOISE = "noise"
COMMAND_KINDS = (AIRSPEED_JOINT, SETTING_ANGLE_JOINT, PLUCK_JOINT, STOP_JOINT, RAMP_RATE, NOISE)

#: |θ₀| the root support can be set to [rad] (28.6°).
MAX_SETTING_ANGLE = 0.5
#: |Δφ_r| of one pluck [rad] (17°).
MAX_PLUCK = 0.3
#: Latest stamp a command may carry [ns] (about 11.6 days of simulated time).
MAX_STAMP_NS = 10**15
#: The cam's travel [rad] (5°) and the shake table's [m] (10 mm): a command beyond is refused.
CAM_LIMIT = math.radians(5.0)
TABLE_LIMIT = 0.010
#: Most points one trajectory segment or message may carry, and most commands queued at once.
MAX_POINTS = 100_000
MAX_PENDING = 100_000
#: Samples per noise generator: sample k's noise comes from the generator of k // NOISE_CHUNK.
NOISE_CHUNK = 1024
#: Largest number of samples integrated in one integrator call.
_MAX_CHUNK = 4096


@dataclass(frozen=True)
class NoiseLevels:
    """Standard deviations of the white sensor noise: angle channels (twists, root and cam
    pitch) [rad], tip deflections [m], strains [-]."""

    angle: float = 0.0
    deflection: float = 0.0
    strain: float = 0.0

    def __post_init__(self) -> None:
        for name in ("angle", "deflection", "strain"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) \
                    or not (math.isfinite(value) and 0.0 <= value <= 0.1):
                raise SimulationError(f"noise {name}={value!r} must be within 0..0.1")


@dataclass(frozen=True)
class RigConfig:
    """What the rig is at its first sample (SI, radians).

    ``airspeed`` is the tunnel's airspeed and setpoint at sample 0 (the blade starts at rest
    there, or plucked by ``initial_root_pitch``). ``method`` and ``substeps`` are those of
    :class:`blade_sim.integrate.Integrator` (default: one exponential step per sample).
    """

    model: BladeModel
    sample_rate: float = 1000.0
    setting_angle: float = 0.0
    geometric_nonlinearity: bool = True
    stall: bool = True
    airspeed: float = 0.0
    ramp_rate: float = 2.0
    noise: NoiseLevels = field(default_factory=NoiseLevels)
    noise_seed: int = 0
    limits: DivergenceLimits = field(default_factory=DivergenceLimits)
    initial_root_pitch: float = 0.0
    on_trip: str = "continue"
    substeps: int | None = None
    method: str = "exponential"
    turbulence: Turbulence = field(default_factory=Turbulence)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.sample_rate) and 10.0 <= self.sample_rate <= 20000.0):
            raise SimulationError(f"sample_rate={self.sample_rate!r} Hz must be within 10..20000")
        if self.on_trip not in ("continue", "stop"):
            raise SimulationError(f"on_trip={self.on_trip!r}: choose continue or stop")
        _check_angle("setting_angle", self.setting_angle, MAX_SETTING_ANGLE)
        _check_angle("initial_root_pitch", self.initial_root_pitch, MAX_PLUCK)
        check_airspeed(self.airspeed)
        if isinstance(self.noise_seed, bool) or not isinstance(self.noise_seed, int) \
                or self.noise_seed < 0:
            raise SimulationError(f"noise_seed={self.noise_seed!r} must be an integer >= 0")


def _check_angle(name: str, value: float, limit: float) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) \
            or not (math.isfinite(value) and abs(value) <= limit):
        raise SimulationError(f"{name}={value!r} rad must be finite and within ±{limit:g} rad")
    return float(value)


@dataclass(frozen=True)
class Command:
    """One rig command: ``kind`` (a joint of /excitation/command, :data:`RAMP_RATE` or
    :data:`NOISE`), its ``value`` (m/s, rad, m/s², or :class:`NoiseLevels`) and the stamp [ns]
    at which it takes effect (None: at the next sample, as an operator's live change does)."""

    kind: str
    value: Any = 0.0
    stamp_ns: int | None = None


@dataclass(frozen=True)
class Segment:
    """A piece of the cam (``cam_pitch`` [rad]) or shake-table (``table_lateral`` [m])
    trajectory: points (t [ns], x, ẋ, ẍ); it replaces the stored points from its first time."""

    joint: str
    times_ns: NDArray[np.int64]
    position: FloatArray
    velocity: FloatArray
    acceleration: FloatArray

    @property
    def start_ns(self) -> int:
        return int(self.times_ns[0])


@dataclass(frozen=True)
class RigEvent:
    """Something the rig did, for ``/blade/events``: ``kind`` (a key of
    :data:`blade_sim.interface.EVENT_NAMES`), the stamp [ns] of the sample where it happened, a
    sentence, the severity ("ok", "warn", "error") and the keys (values as strings)."""

    kind: str
    stamp_ns: int
    message: str
    level: str = "ok"
    values: dict[str, str] = field(default_factory=dict)


@dataclass(frozen=True)
class RigSamples:
    """Samples produced by one :meth:`Rig.advance`: stamps [ns] and values[K, channels]."""

    stamps_ns: NDArray[np.int64]
    values: FloatArray

    @property
    def times(self) -> FloatArray:
        """Stamps in seconds, as a reader recombines them from the header (bit for bit)."""
        return stamps_to_seconds(self.stamps_ns)

    def __len__(self) -> int:
        return int(self.stamps_ns.size)


def _noise_class(name: str) -> int:
    """0 angle, 1 deflection, 2 strain, −1 noise-free (rates, table, airspeed)."""
    if name.startswith("strain"):
        return 2
    if name in ("tip_lag", "tip_flap"):
        return 1
    if name.endswith("twist") or name in ("root_pitch", "cam_pitch"):
        return 0
    return -1


class Rig:
    """The Tang-Dowell rig stepped on its sample grid (see the module docstring).

    Parameters
    ----------
    config : RigConfig
    backend : {"numba", "numpy"}
        The integrator's backend (:class:`~blade_sim.integrate.Integrator`).
    """

    def __init__(self, config: RigConfig, *, backend: str = "numba") -> None:
        self.config = config
        model = config.model
        self.fs = float(config.sample_rate)
        self.has_spring = model.root.condition == "spring"
        self._cam = GatedSignal(CommandBuffer(CAM_JOINT))
        self._table = GatedSignal(CommandBuffer(TABLE_JOINT))
        turbulent = config.turbulence.enabled
        self._gusts = GustGenerator(config.turbulence, self.fs) if turbulent else None
        self._gust_signal = SampledGust(self.fs) if turbulent else None
        self.system = BladeSystem(
            model, OperatingPoint(airspeed=config.airspeed, setting_angle=config.setting_angle,
                                  geometric_nonlinearity=config.geometric_nonlinearity,
                                  stall=config.stall),
            Excitation(pitch=self._cam if self.has_spring else None, lateral=self._table,
                       gust=self._gust_signal))
        initial = None
        if config.initial_root_pitch:
            if not self.has_spring:
                raise SimulationError("initial_root_pitch needs a spring root")
            initial = self.system.pluck_state(config.initial_root_pitch)
        self.integrator = Integrator(self.system, sample_rate=self.fs, substeps=config.substeps,
                                     method=config.method,
                                     initial_state=initial, limits=config.limits,
                                     backend=backend)
        self.tunnel = Tunnel(config.airspeed, config.ramp_rate, sample_rate=self.fs)
        self.channels = [*self.system.output_channels, *RIG_CHANNELS]
        self._noise_class = np.array([_noise_class(c) for c in self.channels])
        self.noise = config.noise
        self._noise_cache: tuple[int, FloatArray] | None = None
        self._heap: list[tuple[int, int, Command, bool]] = []
        self._seq = 0
        self._events: list[RigEvent] = []
        self.latched = False
        self.stopping = False
        self.finished = False
        self.late_commands = 0
        self.ignored_commands = 0
        self.trips = 0

    # ------------------------------------------------------------------ time
    @property
    def index(self) -> int:
        """Index of the current sample (the state the next step starts from)."""
        return self.integrator.sample_index

    @property
    def stamp_ns(self) -> int:
        """Stamp of the current sample [ns]."""
        return sample_stamp_ns(self.index, self.fs)

    @property
    def time(self) -> float:
        """Time of the current sample [s]."""
        return self.index / self.fs

    @property
    def airspeed(self) -> float:
        """Tunnel airspeed at the current sample [m/s]."""
        return self.tunnel.speed(self.index)

    @property
    def pending_commands(self) -> int:
        """Commands queued for a later sample."""
        return len(self._heap)

    def trajectory(self, joint: str) -> CommandBuffer:
        """The stored points of the cam (``cam_pitch``) or table (``table_lateral``)."""
        return (self._cam if joint == CAM_JOINT else self._table).signal

    def samples_before(self, horizon_ns: int) -> int:
        """How many samples can be computed with stamps strictly before a schedule horizon.

        A horizon H promises every command stamped before H and the trajectories up to H. The
        samples before H need nothing later (their RK4 stages end at most a rounding error past
        their stamp, still inside the known trajectory), so they come out the same whether the
        next segment, which starts at H, has arrived or not."""
        return max(0, last_sample_at_or_before(horizon_ns - 1, self.fs) - self.index)

    # ------------------------------------------------------------------ commands
    def schedule(self, command: Command | Segment) -> None:
        """Queue a command at its stamp, or insert a trajectory segment.

        Raises
        ------
        SimulationError
            A malformed command (unknown kind, non-finite or out-of-range value or stamp, times
            not increasing); nothing is queued then.
        """
        if isinstance(command, Segment):
            self._add_segment(command)
            return
        validate_command(command)
        if self.finished:
            self._ignore(command, "the run has finished")
            return
        if len(self._heap) >= MAX_PENDING:
            raise SimulationError(f"{len(self._heap)} commands are queued already; at most "
                                  f"{MAX_PENDING}")
        if command.stamp_ns is None:
            index, late = self.index, False
        else:
            target = first_sample_at_or_after(command.stamp_ns, self.fs)
            index, late = max(target, self.index), target < self.index
        heapq.heappush(self._heap, (index, self._seq, command, late))
        self._seq += 1

    def _add_segment(self, segment: Segment) -> None:
        if segment.joint not in TRAJECTORY_JOINTS:
            raise SimulationError(f"segment joint {segment.joint!r}: expected one of "
                                  f"{list(TRAJECTORY_JOINTS)}")
        times = np.asarray(segment.times_ns, dtype=np.int64)
        if times.size == 0:
            return
        if times.size > MAX_POINTS:
            raise SimulationError(f"{segment.joint}: {times.size} points in one segment; at most "
                                  f"{MAX_POINTS}")
        if np.any(times < 0) or np.any(times > MAX_STAMP_NS):
            raise SimulationError(f"{segment.joint}: point times must be within "
                                  f"0..{MAX_STAMP_NS} ns")
        limit = CAM_LIMIT if segment.joint == CAM_JOINT else TABLE_LIMIT
        position = np.asarray(segment.position, dtype=float)
        if np.any(np.abs(position) > limit):   # (NaN is refused by the buffer below)
            raise SimulationError(f"{segment.joint}: a position of "
                                  f"{float(np.max(np.abs(position))):g} is beyond the rig's "
                                  f"travel ±{limit:g} {'rad' if limit == CAM_LIMIT else 'm'}")
        if segment.joint == CAM_JOINT and not self.has_spring:
            raise SimulationError("cam_pitch needs a spring root (the clamped blade has no cam)")
        buffer = (self._cam if segment.joint == CAM_JOINT else self._table).signal
        buffer.add(stamps_to_seconds(times), segment.position, segment.velocity,
                   segment.acceleration)
        if self.finished:
            return
        if segment.start_ns < self.stamp_ns:
            self.late_commands += 1
            self._emit("late_segment", f"{segment.joint} segment from "
                       f"{segment.start_ns * 1e-9:.6f} s arrived at {self.time:.6f} s", "warn",
                       joint=segment.joint, stamp_ns=segment.start_ns, applied_ns=self.stamp_ns)

    def _apply_due(self) -> None:
        while self._heap and self._heap[0][0] <= self.index and not self.finished:
            _, _, command, late = heapq.heappop(self._heap)
            self._apply(command, late)

    def _apply(self, command: Command, late: bool) -> None:
        kind, value = command.kind, command.value
        if kind == PLUCK_JOINT and (self.latched or self.stopping):
            self._ignore(command, "safety latch" if self.latched else "the run is stopping")
            return
        if kind == PLUCK_JOINT and not self.has_spring:
            self._ignore(command, "a pluck needs a spring root")
            return
        if kind == AIRSPEED_JOINT and value > 0.0 and self.stopping:
            self._ignore(command, "the run is stopping (rig_stop, or a trip with on_trip=stop)")
            return
        if kind == AIRSPEED_JOINT and self.latched and value > 0.0:
            self.latched = False
            self._cam.open(self.time)
            self._table.open(self.time)
            self._emit("released", f"safety latch released by the setpoint {value:g} m/s at "
                       f"t = {self.time:.4f} s")
        if late:
            self.late_commands += 1
        if kind == AIRSPEED_JOINT:
            self.tunnel.set(value, self.index)
        elif kind == RAMP_RATE:
            self.tunnel.set_ramp_rate(value, self.index)
        elif kind == SETTING_ANGLE_JOINT:
            self.system.setting_angle = float(value)
        elif kind == PLUCK_JOINT:
            self.integrator.y = self.integrator.y + self.system.pluck_state(float(value))
        elif kind == NOISE:
            self.noise = value
        elif kind == STOP_JOINT:      # the end of the run: excitation off, tunnel down
            self.stopping = True
            self.tunnel.set(0.0, self.index)
            self._cam.close(self.time)
            self._table.close(self.time)
        shown = ("" if kind == STOP_JOINT else
                 f" {value}" if kind == NOISE else f" {float(value):g}")
        when = "immediate" if command.stamp_ns is None else f"stamped {command.stamp_ns} ns"
        self._emit("command", f"{kind}{shown} at t = {self.time:.4f} s ({when}"
                   f"{', LATE' if late else ''})", "warn" if late else "ok", command=kind,
                   value=_value_text(value), stamp_ns="" if command.stamp_ns is None
                   else command.stamp_ns, applied_ns=self.stamp_ns, late=str(late).lower())

    def _ignore(self, command: Command, why: str) -> None:
        self.ignored_commands += 1
        self._emit("ignored", f"{command.kind} ignored: {why}", "warn", command=command.kind,
                   value=_value_text(command.value),
                   stamp_ns="" if command.stamp_ns is None else command.stamp_ns, reason=why)

    # ------------------------------------------------------------------ integration
    def advance(self, samples: int, *, horizon_ns: int | None = None) -> RigSamples:
        """Integrate up to ``samples`` samples (fewer before a schedule horizon, see
        :meth:`samples_before`, or when the run finishes), applying every command due; returns
        the new samples (not the current one)."""
        if horizon_ns is not None:
            samples = min(samples, self.samples_before(horizon_ns))
        stamps: list[NDArray[np.int64]] = []
        rows: list[FloatArray] = []
        remaining = max(0, int(samples))
        while remaining > 0 and not self.finished:
            self._apply_due()
            if self.finished:
                break
            chunk = min(remaining, _MAX_CHUNK)
            if self._heap:
                chunk = min(chunk, self._heap[0][0] - self.index)
            if self.stopping:
                rest = self.tunnel.at_rest_from(self.index)
                if rest == self.index:
                    self._finish()
                    break
                chunk = min(chunk, rest - self.index)
            start = self.index
            speeds = self.tunnel.speeds(start, chunk)
            if self._gusts is not None:
                snapshot = self._gusts.snapshot()
                t, outputs, exc, _ = self.integrator.advance(
                    chunk, airspeeds=speeds + self._gust_samples(start, speeds))
                if t.size < chunk:                  # stopped short: regenerate what was used
                    self._gusts.restore(snapshot)
                    self._gust_samples(start, speeds[:t.size])
            else:
                t, outputs, exc, _ = self.integrator.advance(chunk, airspeeds=speeds)
            count = t.size
            if count:
                indices = np.arange(start + 1, start + 1 + count)
                stamps.append(np.rint(indices / self.fs * 1e9).astype(np.int64))
                rows.append(self._measure(start + 1, outputs, exc,
                                          self.tunnel.speeds(start + 1, count)))
            remaining -= count
            if self.integrator.diverged:
                self._trip()
        for gate in (self._cam, self._table):
            gate.signal.prune(self.time - 1.0)
        width = len(self.channels)
        return RigSamples(np.concatenate(stamps) if stamps else np.zeros(0, dtype=np.int64),
                          np.concatenate(rows) if rows else np.zeros((0, width)))

    def _gust_samples(self, start: int, speeds: FloatArray) -> FloatArray:
        """Advance the turbulence over the periods from sample ``start`` with mean airspeeds
        ``speeds``: stores w_g at samples start … start + n for the integrator and returns u_g
        at the start of each period (added to its airspeed)."""
        n = speeds.size
        assert self._gusts is not None and self._gust_signal is not None   # a turbulent rig
        normalised = np.vstack([self._gusts.last[None, :], self._gusts.extend(speeds)])
        level = self.config.turbulence.intensity * self.tunnel.speeds(start, n + 1)
        self._gust_signal.set(start, level * normalised[:, 1])
        return level[:n] * normalised[:n, 0]

    def _measure(self, first: int, outputs: FloatArray, excitation: FloatArray,
                 speeds: FloatArray) -> FloatArray:
        """The instrument channels of samples ``first`` …: the blade's outputs, the cam pitch,
        the table acceleration and the airspeed at each sample, plus sensor noise. (The sample
        period from k to k + 1 is integrated at the airspeed of sample k: the tunnel speed is
        constant within a period and ramps from one period to the next.)"""
        values = np.column_stack([outputs, excitation[:, 0], excitation[:, 2], speeds])
        std = np.array([self.noise.angle, self.noise.deflection, self.noise.strain])
        level = np.where(self._noise_class >= 0, std[np.maximum(self._noise_class, 0)], 0.0)
        noisy = np.flatnonzero(level > 0.0)
        if noisy.size:
            values[:, noisy] += self._normals(first, values.shape[0])[:, noisy] * level[noisy]
        return values

    def _normals(self, first: int, count: int) -> FloatArray:
        """Standard normal noise of samples ``first`` … ``first + count − 1`` (rows), drawn from
        the generator of each sample's chunk (seed, index // NOISE_CHUNK)."""
        width = len(self.channels)
        out = np.empty((count, width))
        k = first
        while k < first + count:
            chunk = k // NOISE_CHUNK
            if self._noise_cache is None or self._noise_cache[0] != chunk:
                rng = np.random.default_rng(np.random.SeedSequence([self.config.noise_seed,
                                                                    chunk]))
                self._noise_cache = (chunk, rng.standard_normal((NOISE_CHUNK, width)))
            lo = k - chunk * NOISE_CHUNK
            n = min(NOISE_CHUNK - lo, first + count - k)
            out[k - first:k - first + n] = self._noise_cache[1][lo:lo + n]
            k += n
        return out

    def _trip(self) -> None:
        """The safety interlock (see the module docstring)."""
        reason = self.integrator.message
        failed_at = self.integrator.divergence_time
        self.trips += 1
        self.integrator.restart()
        self.tunnel.set(0.0, self.index)
        self._cam.close(self.time)
        self._table.close(self.time)
        self.latched = True
        stop = self.config.on_trip == "stop"
        if stop:
            self.stopping = True
        action = ("excitation stopped, tunnel ramping to 0, blade restarted at rest; "
                  + ("the run ends when the tunnel is at rest" if stop
                     else "latched until a new airspeed setpoint"))
        self._emit("safety", f"divergence: {reason}", "error",
                   time=f"{self.time:.6f}",
                   divergence_time="" if failed_at is None else f"{failed_at:.6f}",
                   airspeed=f"{self.tunnel.speed(self.index):.6g}", action=action)

    def _finish(self) -> None:
        self.finished = True
        self._emit("finished", f"run finished at t = {self.time:.4f} s after {self.index} "
                   f"samples", samples=self.index, late_commands=self.late_commands,
                   ignored_commands=self.ignored_commands, trips=self.trips,
                   time=f"{self.time:.6f}")

    # ------------------------------------------------------------------ events
    def _emit(self, kind: str, message: str, level: str = "ok", **values: object) -> None:
        self._events.append(RigEvent(kind, self.stamp_ns, message, level,
                                     {k: str(v) for k, v in values.items()}))

    def pop_events(self) -> list[RigEvent]:
        """The events since the last call, oldest first."""
        events, self._events = self._events, []
        return events


def _value_text(value: Any) -> str:
    if isinstance(value, NoiseLevels):
        return f"{value.angle!r},{value.deflection!r},{value.strain!r}"
    return repr(float(value))


def validate_command(command: Command) -> None:
    """Raise SimulationError for a malformed command."""
    kind, value, stamp = command.kind, command.value, command.stamp_ns
    if kind not in COMMAND_KINDS:
        raise SimulationError(f"unknown command {kind!r}; expected one of {list(COMMAND_KINDS)}")
    if stamp is not None and (isinstance(stamp, bool) or not isinstance(stamp, (int, np.integer))
                              or not 0 <= stamp <= MAX_STAMP_NS):
        raise SimulationError(f"{kind}: stamp {stamp!r} ns must be an integer within "
                              f"0..{MAX_STAMP_NS}")
    if kind == NOISE:
        if not isinstance(value, NoiseLevels):
            raise SimulationError("noise: the value must be NoiseLevels")
        return
    if isinstance(value, bool) or not isinstance(value, (int, float, np.floating)) \
            or not math.isfinite(value):
        raise SimulationError(f"{kind}: value {value!r} must be a finite number")
    if kind == AIRSPEED_JOINT:
        check_airspeed(float(value))
    elif kind == RAMP_RATE:
        if not 0.01 <= value <= 50.0:
            raise SimulationError(f"{RAMP_RATE} {value:g} m/s^2 must be within 0.01..50")
    elif kind == SETTING_ANGLE_JOINT:
        _check_angle("setting_angle", float(value), MAX_SETTING_ANGLE)
    elif kind == PLUCK_JOINT:
        _check_angle("root_pluck", float(value), MAX_PLUCK)


# --------------------------------------------------------------------------------- from params
def rig_config_from_parameters(parameters: Mapping[str, Any], *,
                               blade_text: str | None = None,
                               blade_dir: str | Path | None = None) -> RigConfig:
    """The :class:`RigConfig` named by the ``simulator`` node's parameters (msg_docs/nodes/
    simulator.md): one place for that mapping, used by the node and by ``bag rerun``.

    ``blade_text`` (the blade file's YAML, as a bag stores it) is used instead of reading
    ``blade_file`` when given; relative paths in it (a polar CSV) resolve against ``blade_dir``.

    Raises
    ------
    ValueError
        (a :class:`~blade_sim.errors.BladeSimError`) for a bad blade file or parameter.
    """
    p = dict(parameters)
    overrides: dict[str, Any] = {}
    if p.get("root_condition"):
        overrides["root.condition"] = p["root_condition"]
    if p.get("freeplay_half_width", -1.0) >= 0.0:
        overrides["root.freeplay_half_width"] = p["freeplay_half_width"]
    if p.get("modes"):
        overrides["discretisation.modes"] = p["modes"]
    if p.get("strips"):
        overrides["discretisation.strips"] = p["strips"]
    if blade_text is not None:
        import yaml

        from .params import _apply_overrides
        from .textfiles import InputFileError, load_yaml

        try:
            data, _lines = load_yaml(blade_text)
        except (InputFileError, yaml.YAMLError) as exc:
            raise ParameterError("blade_file", f"the stored blade file: {exc}") from exc
        if overrides:
            data = _apply_overrides(data, overrides)
        model = blade_from_dict(data, base_dir=Path(blade_dir) if blade_dir else None)
    else:
        model = load_blade(p.get("blade_file", "model_II"), overrides)
    return RigConfig(
        model=model, sample_rate=float(p.get("sample_rate", 1000.0)),
        setting_angle=float(p.get("setting_angle", 0.0)),
        geometric_nonlinearity=bool(p.get("geometric_nonlinearity", True)),
        stall=bool(p.get("stall", True)), airspeed=float(p.get("airspeed", 0.0)),
        ramp_rate=float(p.get("airspeed_ramp_rate", 2.0)),
        noise=NoiseLevels(float(p.get("noise_angle", 0.0)), float(p.get("noise_deflection", 0.0)),
                          float(p.get("noise_strain", 0.0))),
        noise_seed=int(p.get("noise_seed", 0)),
        limits=DivergenceLimits(float(p.get("limit_tip_deflection", 0.25)),
                                float(p.get("limit_twist", 0.7))),
        initial_root_pitch=float(p.get("initial_root_pitch", 0.0)),
        on_trip=str(p.get("on_trip", "continue")),
        turbulence=Turbulence(float(p.get("turbulence_intensity", 0.0)),
                              float(p.get("turbulence_length_scale", 0.2)),
                              int(p.get("turbulence_seed", 0))))
