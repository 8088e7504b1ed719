"""Nonlinear time-domain sweeps (Figs. 3 and 13) and forced response (Fig. 4).

:func:`lco_sweep` integrates Eq. (20) without external forces at each airspeed, from the static
equilibrium disturbed by a root pitch φ_r(0) (the paper's initial disturbance), and classifies
the settled motion in an analysis window:

* ``static`` — the motion dies out: the settled amplitude is below ``static_tolerance`` or below
  10 % of the initial disturbance and not growing (with zero structural damping the lag modes
  have almost no aerodynamic damping, Eq. 5 using the free-stream ½ρU², and ring on faintly);
* ``growing`` — still growing at the end of the window (an instability not yet settled);
* ``lco`` — a bounded periodic oscillation (period n in ``motion_class``: ``period-2`` …);
* ``quasi-periodic``, ``chaotic``, ``random`` or ``indeterminate`` — bounded and not periodic,
  named by the analyzer's classifier (:func:`blade_analysis.classify.classify_motion`: one
  vocabulary for the sweeps, the maps and the live analysis; "indeterminate" when the window
  holds too few cycles to tell, msg_docs/nodes/analyzer.md);
* ``diverged`` — an amplitude limit was exceeded (:class:`~blade_sim.integrate.DivergenceLimits`).

LC_u and LC_l are the upper and lower bounds of the chosen channel (default the tip twist, as in
Fig. 3) over the window. The points run as one compiled ensemble on all cores.

:func:`forced_response` gives amplitude (half peak-to-peak, or rms when aperiodic) of flap, lag
and twist against excitation frequency, for pitch-cam or shake-table excitation, either from the
perturbation equations about the static equilibrium (the paper's Case A procedure, "static
nonlinearities are taken into account, but the dynamic response per se is linearized") or by
nonlinear time integration.
"""

from __future__ import annotations

import math
import multiprocessing
import os
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from blade_analysis import classify as motion_classes

from blade_sim import kernel
from blade_sim.errors import BladeSimError
from blade_sim.excitation import Excitation
from blade_sim.integrate import DivergenceLimits, simulate, simulate_ensemble
from blade_sim.params import BladeModel
from blade_sim.stability import _kept_states, jacobian
from blade_sim.statics import ConvergenceError, solve_static
from blade_sim.system import BladeSystem, OperatingPoint

__all__ = ["ForcedResponse", "SweepPoint", "classify_motion", "forced_response", "lco_sweep",
           "onset_and_divergence"]

FloatArray = NDArray[np.float64]

#: Poincaré section values kept per sweep point (the latest local maxima of its window).
MAX_SECTION = 64

#: The bounded, non-periodic statuses (the analyzer's classes other than periodic).
NONPERIODIC = ("quasi-periodic", "chaotic", "random", "indeterminate")

#: A settled oscillation smaller than this fraction of the initial disturbance, and not growing,
#: is residual ringing of the nearly undamped lag modes, not a limit cycle.
RESIDUAL_FRACTION = 0.10


@dataclass(frozen=True)
class SweepPoint:
    """Settled motion at one airspeed (angles in rad, lengths in m)."""

    airspeed: float
    status: str
    upper: float
    lower: float
    mean: float
    amplitude: float
    frequency: float
    peak_scatter: float
    divergence_time: float | None
    initial_root_pitch: float
    motion_class: str = ""          # the classifier's description: period-n, chaotic, …
    section: tuple[float, ...] = ()  # the window's local maxima, the latest MAX_SECTION


def classify_motion(x: FloatArray, sample_rate: float, *, disturbance: float = 0.0,
                    static_tolerance: float = 1e-4, forcing_frequency: float | None = None
                    ) -> tuple[str, float, float, str]:
    """(status, dominant frequency [Hz], relative scatter of the local maxima, class
    description) of a settled window; see the module docstring for the statuses.

    ``disturbance`` is the size of the initial disturbance in the units of ``x`` (for the 10 %
    residual rule); ``forcing_frequency`` [Hz] makes the periodicity test stroboscopic.
    """
    ptp = float(np.ptp(x))
    quarter = max(4, x.size // 4)
    first, last = float(np.ptp(x[:quarter])), float(np.ptp(x[-quarter:]))
    growing = last > 1.2 * first
    if 0.5 * ptp < static_tolerance or (0.5 * ptp < RESIDUAL_FRACTION * abs(disturbance) and not growing):
        return "static", 0.0, 0.0, "static"
    centred = x - np.mean(x)
    spectrum = np.abs(np.fft.rfft(centred * np.hanning(x.size)))
    k = int(np.argmax(spectrum[1:])) + 1
    if 1 <= k < spectrum.size - 1:  # parabolic interpolation of the peak bin
        a, b, c = np.log(spectrum[k - 1:k + 2] + 1e-300)
        k = k + 0.5 * (a - c) / (a - 2 * b + c)
    frequency = float(k * sample_rate / x.size)
    interior = (x[1:-1] > x[:-2]) & (x[1:-1] >= x[2:])
    peaks = x[1:-1][interior]
    scatter = float(np.std(peaks) / ptp) if peaks.size > 2 else 0.0
    if growing:
        return "growing", frequency, scatter, "growing"
    found = motion_classes.classify_motion(
        x, sample_rate, dominant_frequency=frequency,
        forcing_period=1.0 / forcing_frequency if forcing_frequency else None)
    status = "lco" if found.label == "periodic" else found.label
    return status, frequency, scatter, found.description


def _sweep_system(model: BladeModel, U: float, theta0: float, geometric: bool, stall: bool
                  ) -> BladeSystem:
    return BladeSystem(model, OperatingPoint(airspeed=U, setting_angle=theta0,
                                             geometric_nonlinearity=geometric, stall=stall))


def _sweep_start(system: BladeSystem, pluck: float) -> FloatArray:
    """The static equilibrium (or rest, if it does not converge) plus the root-pitch pluck."""
    try:
        y0 = solve_static(system).state
    except ConvergenceError:
        y0 = system.zero_state()
    if system.structure.spring is not None:
        y0 = y0 + system.pluck_state(pluck)
    return y0


def _classified(U: float, x: FloatArray, pluck: float, diverged: bool,
                divergence_time: float | None, settle: float, sample_rate: float) -> SweepPoint:
    if diverged:
        return SweepPoint(U, "diverged", float(np.max(x)), float(np.min(x)), float(np.mean(x)),
                          0.5 * float(np.ptp(x)), 0.0, 0.0, divergence_time, pluck, "diverged")
    window = x[int(settle * sample_rate):]
    status, freq, scatter, description = classify_motion(window, sample_rate, disturbance=pluck)
    interior = (window[1:-1] > window[:-2]) & (window[1:-1] >= window[2:])
    section = tuple(float(v) for v in window[1:-1][interior][-MAX_SECTION:])
    return SweepPoint(U, status, float(np.max(window)), float(np.min(window)),
                      float(np.mean(window)), 0.5 * float(np.ptp(window)), freq, scatter, None,
                      pluck, description, section)


def _sweep_point(args: tuple) -> SweepPoint:
    (model, U, theta0, geometric, stall, pluck, duration, settle, channel, sample_rate,
     limits, backend) = args
    system = _sweep_system(model, U, theta0, geometric, stall)
    result = simulate(system, duration, sample_rate=sample_rate,
                      initial_state=_sweep_start(system, pluck), limits=limits, backend=backend)
    return _classified(U, result.channel(channel), pluck, result.diverged,
                       result.divergence_time, settle, sample_rate)


def _starts_job(args: tuple) -> list[FloatArray]:
    """The plucked start states of several plucks at one airspeed: one static solve."""
    model, U, theta0, geometric, stall, plucks = args
    system = _sweep_system(model, U, theta0, geometric, stall)
    rest = _sweep_start(system, 0.0)
    if system.structure.spring is None:
        return [rest for _ in plucks]
    return [rest + system.pluck_state(p) for p in plucks]


def _ensemble_sweep(model: BladeModel, jobs: list[tuple[float, float]], theta0: float,
                    geometric: bool, stall: bool, duration: float, settle: float, channel: str,
                    sample_rate: float, limits: DivergenceLimits | None,
                    processes: int | None) -> list[SweepPoint]:
    """All (airspeed, pluck) jobs as one compiled ensemble (:func:`simulate_ensemble`)."""
    if not jobs:
        return []
    # the statics run per point over the cores (a freeplay case solves three smooth branches,
    # ~0.04 s per airspeed)
    by_speed: dict[float, list[int]] = {}
    for k, (U, _pluck) in enumerate(jobs):
        by_speed.setdefault(U, []).append(k)
    per_speed = _map(_starts_job, [(model, U, theta0, geometric, stall,
                                    [jobs[k][1] for k in members])
                                   for U, members in by_speed.items()], processes)
    starts = np.empty((len(jobs), per_speed[0][0].size))
    for members, states in zip(by_speed.values(), per_speed):
        for k, state in zip(members, states):
            starts[k] = state
    shared = _sweep_system(model, jobs[0][0], theta0, geometric, stall)
    speeds = np.array([U for U, _ in jobs])
    if not shared.aerodynamics_on or np.any(speeds == 0.0):
        return [_sweep_point((model, U, theta0, geometric, stall, pluck, duration, settle,
                              channel, sample_rate, limits, "numba")) for U, pluck in jobs]
    result = simulate_ensemble(shared, duration, airspeeds=speeds, initial_states=starts,
                               sample_rate=sample_rate, limits=limits)
    x_all = result.channel(channel)
    points = []
    for m, (U, pluck) in enumerate(jobs):
        valid = int(result.valid_samples[m])
        diverged = result.status[m] == "diverged"
        points.append(_classified(U, x_all[m, :valid], pluck, diverged,
                                  float(result.divergence_times[m]) if diverged else None,
                                  settle, sample_rate))
    return points


def _map(function, jobs: list, processes: int | None) -> list:
    workers = min(len(jobs), processes or os.cpu_count() or 1)
    if workers <= 1:
        return [function(job) for job in jobs]
    context = multiprocessing.get_context("fork" if os.name == "posix" else "spawn")
    with ProcessPoolExecutor(max_workers=workers, mp_context=context) as pool:
        return list(pool.map(function, jobs))


def lco_sweep(model: BladeModel, airspeeds: Sequence[float], *, setting_angle: float = 0.0,
              geometric_nonlinearity: bool = True, stall: bool = True,
              initial_root_pitch: float | Sequence[float] = math.radians(1.0),
              duration: float = 4.0, settle: float = 2.5, channel: str = "tip_twist",
              sample_rate: float = 1000.0, limits: DivergenceLimits | None = None,
              processes: int | None = None, backend: str = "ensemble") -> list[SweepPoint]:
    """Settled motion against airspeed (and against φ_r(0) if several are given).

    Returns one :class:`SweepPoint` per (airspeed, initial disturbance), airspeed-major.
    ``backend``: ``"ensemble"`` (default) integrates all of them as one compiled ensemble,
    vectorised across trajectories on all cores (:func:`~blade_sim.integrate.simulate_ensemble`);
    ``"numba"`` or ``"numpy"`` run one :func:`~blade_sim.integrate.simulate` per point over
    ``processes`` worker processes (with the ensemble, the per-point statics use them). The
    points are the same to round-off (tested).
    """
    if settle >= duration:
        raise BladeSimError(f"settle={settle} s must be shorter than duration={duration} s")
    if backend not in ("ensemble", "numba", "numpy"):
        raise BladeSimError(f"backend={backend!r} must be 'ensemble', 'numba' or 'numpy'")
    plucks = np.atleast_1d(np.asarray(initial_root_pitch, dtype=float))
    if backend == "ensemble":
        return _ensemble_sweep(model, [(float(U), float(p)) for U in airspeeds for p in plucks],
                               setting_angle, geometric_nonlinearity, stall, duration, settle,
                               channel, sample_rate, limits, processes)
    jobs = [(model, float(U), setting_angle, geometric_nonlinearity, stall, float(p), duration,
             settle, channel, sample_rate, limits, backend) for U in airspeeds for p in plucks]
    return _map(_sweep_point, jobs, processes)


def onset_and_divergence(points: Sequence[SweepPoint]) -> tuple[float | None, float | None]:
    """(first airspeed with a sustained oscillation, first airspeed that diverged) of a sweep."""
    onset = next((p.airspeed for p in points if p.status in ("lco", "growing", *NONPERIODIC)),
                 None)
    diverged = next((p.airspeed for p in points if p.status == "diverged"), None)
    return onset, diverged


@dataclass(frozen=True)
class ForcedResponse:
    """Response amplitudes against excitation frequency.

    ``amplitude[channel]`` is an array over ``frequency`` [Hz]: half peak-to-peak for a periodic
    response, rms·√2 when aperiodic (the paper plots rms there); ``periodic`` flags which;
    ``exceeded`` marks frequencies where the response passed the safety limits (amplitude NaN),
    as near the first twist frequency in the paper's test.
    """

    frequency: FloatArray
    amplitude: dict[str, FloatArray]
    periodic: NDArray[np.bool_]
    exceeded: NDArray[np.bool_]
    method: str
    excitation: str


RESPONSE_CHANNELS = ("tip_flap", "tip_lag", "tip_twist", "root_pitch")


def _input_vectors(system: BladeSystem, state: FloatArray, keep: NDArray[np.int64]
                   ) -> tuple[FloatArray, FloatArray, FloatArray]:
    """∂ẏ/∂θ, ∂ẏ/∂v̇_b, ∂ẏ/∂v̈_b at ``state`` (central differences of the compiled rhs)."""
    km = kernel.pack(system, method="rk4")   # the right-hand side only: no step is taken
    U = float(system.airspeed)
    out = []
    for col in range(3):
        e = np.zeros(3)
        e[col] = 1e-6
        plus = kernel.rhs(km, U, state, e[0], e[1], e[2])
        minus = kernel.rhs(km, U, state, -e[0], -e[1], -e[2])
        out.append(((plus - minus) / 2e-6)[keep])
    return out[0], out[1], out[2]


def _forced_point(args: tuple) -> tuple[dict[str, float], bool, bool]:
    model, op, kind, amplitude, freq, duration, settle, sample_rate, backend = args
    from blade_excitation.waveforms import Sine

    signal = Sine(amplitude, freq, ramp=min(0.2, 0.25 * settle))
    excitation = Excitation(pitch=signal) if kind == "pitch" else Excitation(lateral=signal)
    system = BladeSystem(model, op, excitation)
    try:
        y0 = solve_static(system).state
    except ConvergenceError:
        y0 = system.zero_state()
    result = simulate(system, duration, sample_rate=sample_rate, initial_state=y0,
                      backend=backend)
    if result.diverged:
        return {ch: math.nan for ch in RESPONSE_CHANNELS}, False, True
    start = int(settle * sample_rate)
    amps: dict[str, float] = {}
    periodic = True
    for channel in RESPONSE_CHANNELS:
        x = result.channel(channel)[start:]
        if x.size == 0:
            amps[channel] = math.nan
            continue
        status = classify_motion(x, sample_rate, forcing_frequency=freq)[0]
        if channel == "tip_twist":
            periodic = status not in NONPERIODIC
        amps[channel] = (0.5 * float(np.ptp(x)) if status not in NONPERIODIC
                         else math.sqrt(2.0) * float(np.std(x)))
    return amps, periodic, False


def forced_response(model: BladeModel, frequencies: Sequence[float], *, excitation: str = "pitch",
                    amplitude: float = math.radians(1.0), airspeed: float = 15.6,
                    setting_angle: float = math.radians(5.0), geometric_nonlinearity: bool = True,
                    stall: bool = True, method: str = "linearized", duration: float = 4.0,
                    settle: float = 2.5, sample_rate: float = 1000.0,
                    processes: int | None = None, backend: str = "numba") -> ForcedResponse:
    """Forced response to θ = θ_c sin Ωt (``"pitch"``) or v_b = v_bc sin Ωt (``"lateral"``).

    ``method="linearized"`` uses the perturbation equations about the static equilibrium
    (frequency response of the Jacobian, Eq. 16 with forcing); ``"time"`` integrates Eq. (20).
    """
    if excitation not in ("pitch", "lateral"):
        raise BladeSimError(f"excitation={excitation!r} must be 'pitch' or 'lateral'")
    freqs = np.asarray(frequencies, dtype=float)
    op = OperatingPoint(airspeed=airspeed, setting_angle=setting_angle,
                        geometric_nonlinearity=geometric_nonlinearity, stall=stall)
    if method == "linearized":
        system = BladeSystem(model, op)
        eq = solve_static(system)
        keep = _kept_states(system)
        a = jacobian(system, eq.state)[np.ix_(keep, keep)]
        b_theta, b_vd, b_vdd = _input_vectors(system, eq.state, keep)
        c = system._output_matrix[:, keep]  # noqa: SLF001
        idx = [system.output_channels.index(ch) for ch in RESPONSE_CHANNELS]
        amps = {ch: np.empty(freqs.size) for ch in RESPONSE_CHANNELS}
        eye = np.eye(a.shape[0])
        for i, f in enumerate(freqs):
            w = 2.0 * math.pi * f
            b = b_theta if excitation == "pitch" else (1j * w * b_vd - w * w * b_vdd)
            response = c @ np.linalg.solve(1j * w * eye - a, b) * amplitude
            for ch, j in zip(RESPONSE_CHANNELS, idx):
                amps[ch][i] = abs(response[j])
        return ForcedResponse(freqs, amps, np.ones(freqs.size, bool), np.zeros(freqs.size, bool),
                              method, excitation)
    if method != "time":
        raise BladeSimError(f"method={method!r} must be 'linearized' or 'time'")
    jobs = [(model, op, excitation, amplitude, float(f), duration, settle, sample_rate, backend)
            for f in freqs]
    rows = _map(_forced_point, jobs, processes)
    amps = {ch: np.array([r[0][ch] for r in rows]) for ch in RESPONSE_CHANNELS}
    return ForcedResponse(freqs, amps, np.array([r[1] for r in rows]),
                          np.array([r[2] for r in rows]), method, excitation)
