"""Time integration of Eq. (20) on an exact sample grid.

A fixed number of steps per output sample, so every sample lands exactly on t₀ + k/f_s (what
the simulator node publishes). Two methods:

* ``"exponential"`` (default): ETDRK4 with the linear in-vacuo structure integrated exactly in
  its modal coordinates (:mod:`blade_sim.kernel`, "The exponential step"). One step per 1 kHz
  sample: the highest structural mode (167 Hz on model II, ω h = 1.05) is neither damped nor
  detuned, and stalled freeplay LCOs match RK4 at 16 substeps within 0.05 %
  (tests/unit/blade_sim/test_exponential.py).
* ``"rk4"``: classical fourth-order Runge-Kutta, ω_max h ≤ 0.3 by default (4 substeps at
  1 kHz), which it needs because it damps the highest mode by ζ_num > 1e-3 at h = 1 ms (tested).

The freeplay law makes the right-hand side non-smooth at the band edges Δ = Δ±; a substep that
crosses an edge is cut at the crossing, found by Brent's method on the switching function of
the step map, so each step integrates a smooth field and keeps its order (the paper switches
torsion bases at the same instants, "in a time step fashion").

Two backends run the same equations: ``"numba"`` (default) integrates blocks of samples in the
compiled kernel of :mod:`blade_sim.kernel`; ``"numpy"`` steps the readable
:meth:`BladeSystem.rhs <blade_sim.system.BladeSystem.rhs>` (the reference) through the Python
event path below. The kernel locates band-edge crossings itself, by the same steps; a sample that
fails a check (or has more than 16 crossings in one substep) is handed to the Python path, which
reports it.

Divergence: after every sample the measured amplitudes are checked against
:class:`DivergenceLimits`, and every substep is checked for non-finite values. On divergence the
run stops and reports when it happened; no NaN or inf sample is ever returned.
"""

from __future__ import annotations

import math
import threading
import time as _time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from .errors import SimulationError
from .system import BladeSystem

__all__ = ["DivergenceLimits", "EnsembleResult", "Integrator", "SimulationResult", "default_substeps",
           "simulate", "simulate_ensemble"]

FloatArray = NDArray[np.float64]

#: Samples per call of the compiled kernel (bounds the excitation buffer).
_BLOCK_SAMPLES = 4096

#: Largest ω_max·h of the RK4 substep (ω_max: highest in-vacuo structural frequency). At 0.3 the
#: RK4 amplitude error of that mode is ~1e-5 per step and its phase error ~5e-6 rad per step.
MAX_OMEGA_STEP = 0.3

#: Largest step of the exponential method [s]: the linear structure is exact at any step, so
#: what bounds h is the accuracy of the rest (the ONERA states, whose rates scale with U/b, and
#: the nonlinear loads). At 1 ms, one step per 1 kHz sample, the LCO of the benchmarks is within
#: 0.05 % of a 16-substep RK4 run (tests/unit/blade_sim/test_exponential.py).
MAX_EXPONENTIAL_STEP = 1e-3


@dataclass(frozen=True)
class DivergenceLimits:
    """Amplitudes beyond which the motion is declared divergent (the rig's safety limits).

    Attributes
    ----------
    tip_deflection : float
        |v_t| or |w_t| [m]; default 0.25 m (half the model span).
    twist : float
        |φ_t| or |φ_r| [rad]; default 0.7 rad (40°).
    """

    tip_deflection: float = 0.25
    twist: float = 0.7

    def __post_init__(self) -> None:
        for name in ("tip_deflection", "twist"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise SimulationError(f"DivergenceLimits.{name}={value!r} must be finite and > 0")


@dataclass
class SimulationResult:
    """Samples of one run.

    Attributes
    ----------
    time : (K,) sample times [s], exactly t₀ + k/f_s.
    outputs : (K, C) measured channels, named by ``channels`` (SI).
    excitation : (K, 3) cam pitch θ [rad], table displacement v_b [m], table acceleration [m/s²].
    states : (K, 6N+7NN) full states, or None if not recorded.
    status : ``"completed"`` or ``"diverged"``.
    divergence_time : time of the first sample (or substep) beyond the limits, else None.
    message : human-readable reason for the status.
    freeplay_crossings : number of band-edge events located.
    wall_time : seconds of wall clock spent integrating.
    final_state : the last valid state (continue a run from here).
    """

    time: FloatArray
    outputs: FloatArray
    channels: list[str]
    excitation: FloatArray
    states: FloatArray | None
    status: str
    divergence_time: float | None
    message: str
    freeplay_crossings: int
    wall_time: float
    final_state: FloatArray
    sample_rate: float
    substeps: int

    @property
    def diverged(self) -> bool:
        """True if the run stopped on a divergence."""
        return self.status == "diverged"

    def channel(self, name: str) -> FloatArray:
        """One output channel by name."""
        try:
            return self.outputs[:, self.channels.index(name)]
        except ValueError:
            raise KeyError(f"no channel {name!r}; channels are {self.channels}") from None

    @property
    def realtime_factor(self) -> float:
        """Simulated seconds per wall second."""
        simulated = self.time.size / self.sample_rate
        return simulated / self.wall_time if self.wall_time > 0 else math.inf


class _NonFiniteStep(Exception):
    """A partial step of the band-edge search gave a non-finite state (the caller reports the
    divergence; brentq would raise a bare ValueError)."""


def _evaluate(signal: object, times: FloatArray) -> tuple[FloatArray, FloatArray, FloatArray]:
    """(x, ẋ, ẍ) of an excitation signal at many times: vectorised when it offers ``evaluate``."""
    if signal is None:
        zero = np.zeros_like(times)
        return zero, zero, zero
    vectorised = getattr(signal, "evaluate", None)
    if vectorised is not None:
        x, dx, ddx = vectorised(times)
        return np.asarray(x, dtype=float), np.asarray(dx, dtype=float), np.asarray(ddx, dtype=float)
    values = np.array([signal(t) for t in times], dtype=float).reshape(-1, 3)  # type: ignore[operator]
    return values[:, 0], values[:, 1], values[:, 2]


def _stage_excitation(system: BladeSystem, start_time: float, first_step: int, steps: int,
                      h: float) -> FloatArray:
    """(θ, v̇_b, v̈_b, w_g) at the RK4 stage times (t, t + h/2, t + h) of ``steps`` substeps
    from substep ``first_step``: array (steps, 3 stages, 4 channels), for the compiled kernels
    (w_g: the vertical gust of the tunnel turbulence, :mod:`blade_sim.turbulence`)."""
    index = first_step + np.arange(steps, dtype=float)
    flat = (np.stack([index, index + 0.5, index + 1.0], axis=1) * h + start_time).ravel()
    exc = np.empty((steps, 3, 4))
    exc[:, :, 0] = _evaluate(system.excitation.pitch, flat)[0].reshape(-1, 3)
    _vb, vb_dot, vb_ddot = _evaluate(system.excitation.lateral, flat)
    exc[:, :, 1] = vb_dot.reshape(-1, 3)
    exc[:, :, 2] = vb_ddot.reshape(-1, 3)
    exc[:, :, 3] = _evaluate(system.excitation.gust, flat)[0].reshape(-1, 3)
    return exc


def default_substeps(system: BladeSystem, sample_rate: float, method: str = "exponential") -> int:
    """Substeps per sample: h ≤ :data:`MAX_EXPONENTIAL_STEP` for the exponential step, and
    ω_max·h ≤ :data:`MAX_OMEGA_STEP` for RK4."""
    if method == "exponential":
        return max(1, math.ceil(1.0 / (sample_rate * MAX_EXPONENTIAL_STEP) - 1e-9))
    omega_max = 2.0 * math.pi * float(np.max(np.abs(system.structure.natural_frequencies().coupled)))
    return max(1, math.ceil(omega_max / (sample_rate * MAX_OMEGA_STEP)))


def _check_method(method: str) -> None:
    from .kernel import METHODS

    if method not in METHODS:
        raise SimulationError(f"method={method!r} must be one of {', '.join(METHODS)}")


class Integrator:
    """Steps a :class:`BladeSystem` sample by sample (the simulator node drives one of these).

    Parameters
    ----------
    system : BladeSystem
    sample_rate : float
        Output samples per second f_s [Hz].
    substeps : int, optional
        RK4 steps per sample; default :func:`default_substeps`.
    initial_state : ndarray, optional
        Default: the undeformed blade at rest.
    start_time : float
        t₀ [s].
    limits : DivergenceLimits
    backend : {"numba", "numpy"}
        Compiled kernel (default) or the readable reference right-hand side.
    method : {"exponential", "rk4"}
        The step: exponential RK4 with the linear structure exact (default;
        :mod:`blade_sim.kernel`, "The exponential step") or classical RK4.
    """

    def __init__(self, system: BladeSystem, *, sample_rate: float = 1000.0,
                 substeps: int | None = None, initial_state: FloatArray | None = None,
                 start_time: float = 0.0, limits: DivergenceLimits | None = None,
                 backend: str = "numba", method: str = "exponential") -> None:
        if backend not in ("numba", "numpy"):
            raise SimulationError(f"backend={backend!r} must be 'numba' or 'numpy'")
        _check_method(method)
        self.backend = backend
        self.method = method
        if not (math.isfinite(sample_rate) and sample_rate > 0.0):
            raise SimulationError(f"sample_rate={sample_rate!r} Hz must be finite and > 0")
        self.system = system
        self.sample_rate = float(sample_rate)
        self.substeps = (substeps if substeps is not None
                         else default_substeps(system, sample_rate, method))
        if self.substeps < 1:
            raise SimulationError(f"substeps={substeps!r} must be >= 1")
        y0 = system.zero_state() if initial_state is None else np.array(initial_state, dtype=float)
        if y0.shape != (system.layout.size,):
            raise SimulationError(
                f"initial_state has shape {y0.shape}, expected ({system.layout.size},)")
        if not np.all(np.isfinite(y0)):
            raise SimulationError("initial_state contains NaN or inf")
        self.y = y0
        self.start_time = float(start_time)
        self.sample_index = 0
        self.limits = limits or DivergenceLimits()
        self.diverged = False
        self.divergence_time: float | None = None
        self.message = "not started"
        self._crossings = 0
        ch = system.output_channels
        self._deflection_idx = [ch.index("tip_lag"), ch.index("tip_flap")]
        self._twist_idx = [ch.index("tip_twist"), ch.index("root_pitch")]
        self._packed: object | None = None
        self._packed_key: tuple[float, bool] | None = None
        self._modal: object | None = None
        self._rhs = system.rhs if backend == "numpy" else self._compiled_rhs

    def _kernel_model(self) -> object:
        """The packed model, re-packed if θ₀ or the aero switch changed since the last call."""
        from . import kernel

        key = (self.system.setting_angle, self.system.aerodynamics_on)
        if self._packed is None or key != self._packed_key:
            try:
                self._packed = kernel.pack(self.system, method=self.method)
            except ValueError as exc:
                raise SimulationError(str(exc)) from None
            self._packed_key = key
        return self._packed

    def _compiled_rhs(self, t: float, y: FloatArray) -> FloatArray:
        from . import kernel

        exc = self.system.excitation
        _vb, vb_dot, vb_ddot = exc.lateral_at(t)
        return kernel.rhs(self._kernel_model(), self.system.airspeed, y, exc.pitch_at(t),
                          vb_dot, vb_ddot, exc.gust_at(t))

    @property
    def time(self) -> float:
        """Time of the current state [s] (always on the sample grid)."""
        return self.start_time + self.sample_index / self.sample_rate

    # ------------------------------------------------------------------------------------------
    def _rk4(self, t: float, y: FloatArray, h: float) -> FloatArray:
        """One step of the method (RK4 or exponential) from (t, y)."""
        if self.backend == "numba":
            from . import kernel

            exc = self.system.excitation
            stages = np.empty((3, 4))
            for row, ts in enumerate((t, t + 0.5 * h, t + h)):
                _vb, vb_dot, vb_ddot = exc.lateral_at(ts)
                stages[row] = exc.pitch_at(ts), vb_dot, vb_ddot, exc.gust_at(ts)
            return kernel.rk4_step(self._kernel_model(), float(self.system.airspeed), y, h, stages)
        f = self._rhs
        if self.method == "exponential":
            return self._exponential_step(t, y, h)
        k1 = f(t, y)
        k2 = f(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = f(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = f(t + h, y + h * k3)
        return y + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    def _exponential_step(self, t: float, y: FloatArray, h: float) -> FloatArray:
        """ETDRK4 (Cox & Matthews 2002) on ẏ = L y + N(t, y) with L the in-vacuo structure, in
        its modal coordinates: the readable twin of ``kernel._step_core`` (same coefficients,
        :func:`blade_sim.kernel.etd_coefficients`)."""
        from . import kernel

        km = self._modal_model()
        n3 = km.modal_omega.size
        table = np.empty((n3, kernel.ETD_COLUMNS))
        kernel.etd_coefficients(km, h, table)
        to_modal = km.modal_projection
        shapes = km.modal_shapes
        omega, zeta = km.modal_omega, km.modal_zeta

        def split(y_stage: FloatArray, z: FloatArray, ydot: FloatArray
                  ) -> tuple[FloatArray, FloatArray]:
            """(modal force on the rate rows, ONERA-state rates) of N at a stage."""
            eta, rate = z[:n3], z[n3:]
            return to_modal @ ydot[n3:2 * n3] + omega**2 * eta + 2 * zeta * omega * rate, ydot[2 * n3:]

        def block(z: FloatArray, column: int) -> FloatArray:
            e = table[:, column:column + 4]
            eta, rate = z[:n3], z[n3:]
            return np.concatenate([e[:, 0] * eta + e[:, 1] * rate, e[:, 2] * eta + e[:, 3] * rate])

        def force(n: FloatArray, column: int) -> FloatArray:
            return np.concatenate([table[:, column] * n, table[:, column + 1] * n])

        def physical(z: FloatArray, aero: FloatArray) -> FloatArray:
            return np.concatenate([shapes @ z[:n3], shapes @ z[n3:], aero])

        f = self._rhs
        w0 = y[2 * n3:]
        z0 = np.concatenate([to_modal @ y[:n3], to_modal @ y[n3:2 * n3]])
        n1, a1 = split(y, z0, f(t, y))
        za = block(z0, 0) + force(n1, 4)
        ya = physical(za, w0 + 0.5 * h * a1)
        na, aa = split(ya, za, f(t + 0.5 * h, ya))
        zb = block(z0, 0) + force(na, 4)
        yb = physical(zb, w0 + 0.5 * h * aa)
        nb, ab = split(yb, zb, f(t + 0.5 * h, yb))
        zc = block(za, 0) + force(2.0 * nb - n1, 4)
        yc = physical(zc, w0 + h * ab)
        nc, ac = split(yc, zc, f(t + h, yc))
        z1 = block(z0, 6) + force(n1, 10) + force(na + nb, 12) + force(nc, 14)
        return physical(z1, w0 + (h / 6.0) * (a1 + 2.0 * (aa + ab) + ac))

    def _modal_model(self) -> Any:
        """A packed model for the modal data (the numpy backend packs nothing else)."""
        if self.backend == "numba":
            return self._kernel_model()
        if self._modal is None:
            from . import kernel

            self._modal = kernel.pack(self.system, method=self.method)
        return self._modal

    def _substep(self, t: float, y: FloatArray, h: float) -> FloatArray:
        """One substep of length h, cut at every freeplay band-edge crossing."""
        switching = self.system.switching_functions
        remaining = h
        g_start = switching(t, y)
        for _ in range(16):  # at most a few edge crossings fit in one substep
            y_end = self._rk4(t, y, remaining)
            if g_start.size == 0:
                return y_end
            g_end = switching(t + remaining, y_end)
            active = np.abs(g_start) > 1e-13  # a function sitting on its edge just crossed it
            crossed = np.flatnonzero(active & (np.sign(g_start) != np.sign(g_end)))
            if crossed.size == 0:
                return y_end
            t_here, y_here = t, y

            def g_at(tau: float, i: int) -> float:
                value = float(switching(t_here + tau, self._rk4(t_here, y_here, tau))[i])
                if not math.isfinite(value):
                    raise _NonFiniteStep
                return value

            try:
                tau = min(brentq(g_at, 0.0, remaining, args=(int(i),), xtol=1e-13 * h + 1e-15)
                          for i in crossed)
            except _NonFiniteStep:     # the state blows up within the step: a divergence
                return np.full_like(y, np.nan)
            y = self._rk4(t, y, tau)
            t += tau
            remaining -= tau
            self._crossings += 1
            g_start = switching(t, y)
            if remaining <= 1e-12 * h:
                return y
        raise SimulationError(f"more than 16 freeplay crossings in one substep at t={t:.6g} s")

    def _check(self, t: float, out: FloatArray) -> str | None:
        deflection = np.max(np.abs(out[self._deflection_idx]))
        twist = np.max(np.abs(out[self._twist_idx]))
        if deflection > self.limits.tip_deflection:
            return (f"tip deflection {deflection:.4g} m exceeded the limit "
                    f"{self.limits.tip_deflection:.4g} m at t = {t:.4f} s")
        if twist > self.limits.twist:
            return (f"twist {math.degrees(twist):.3g} deg exceeded the limit "
                    f"{math.degrees(self.limits.twist):.3g} deg at t = {t:.4f} s")
        return None

    def advance(self, samples: int, *, record_states: bool = False,
                airspeeds: FloatArray | None = None
                ) -> tuple[FloatArray, FloatArray, FloatArray, FloatArray | None]:
        """Integrate ``samples`` sample periods; returns (time, outputs, excitation, states).

        ``airspeeds`` (one per sample period) ramps the airspeed sample by sample; default: the
        system's airspeed throughout. Stops early, with :attr:`diverged` set, at a divergence;
        the arrays then hold the valid samples only. The initial state is not repeated: sample
        k of a call is at the time reached after k + 1 periods.

        The samples do not depend on how a run is cut into calls: every sample is computed by
        the same operations in the same order whatever the block length (the outputs in the
        kernel's loops, or one row at a time here; no matrix product whose BLAS blocking
        depends on the number of rows), so ``advance(40); advance(60)`` equals ``advance(100)``
        bit for bit.
        """
        system = self.system
        if airspeeds is None:
            airspeeds = np.full(samples, float(system.airspeed))
        else:
            airspeeds = np.ascontiguousarray(airspeeds, dtype=float)
            if airspeeds.shape != (samples,):
                raise SimulationError(f"airspeeds has shape {airspeeds.shape}, expected "
                                      f"({samples},)")
        start_index = self.sample_index
        new_states: list[FloatArray] = []
        new_outputs: list[FloatArray] = []
        remaining = samples
        while remaining > 0 and not self.diverged:
            done = samples - remaining
            if self.backend == "numba":
                block_states, block_outputs = self._compiled_block(
                    min(remaining, _BLOCK_SAMPLES), airspeeds[done:])
                new_states.append(block_states)
                new_outputs.append(block_outputs)
                remaining -= len(block_states)
                if remaining == 0 or self.diverged:
                    break
                done = samples - remaining
            system.airspeed = float(airspeeds[done])
            y = self._python_sample()
            if y is None:
                break
            new_states.append(y[None, :])
            new_outputs.append((system._output_matrix @ y)[None, :])  # noqa: SLF001
            remaining -= 1
        count = self.sample_index - start_index
        if count:
            system.airspeed = float(airspeeds[count - 1])
        times = self.start_time + (np.arange(start_index, self.sample_index) + 1) / self.sample_rate
        size, width = system.layout.size, len(system.output_channels)
        states = np.concatenate(new_states) if new_states else np.zeros((0, size))
        outputs = np.concatenate(new_outputs) if new_outputs else np.zeros((0, width))
        exc = np.zeros((count, 3))
        if count:
            exc[:, 0] = _evaluate(system.excitation.pitch, times)[0]
            lateral = _evaluate(system.excitation.lateral, times)
            exc[:, 1], exc[:, 2] = lateral[0], lateral[2]
        return times, outputs, exc, (states if record_states else None)

    def _python_sample(self) -> FloatArray | None:
        """One sample by the event-locating Python path; None (and stopped) on divergence."""
        h = 1.0 / (self.sample_rate * self.substeps)
        y = self.y
        t0 = self.time
        for k in range(self.substeps):
            y = self._substep(t0 + k * h, y, h)
            if not np.all(np.isfinite(y)):
                break
        t1 = self.start_time + (self.sample_index + 1) / self.sample_rate
        if not np.all(np.isfinite(y)):
            self._stop(t1, f"the state became non-finite near t = {t1:.4f} s")
            return None
        reason = self._check(t1, self.system.outputs(y))
        if reason is not None:
            self._stop(t1, reason)
            return None
        self.y = y
        self.sample_index += 1
        return y

    def _compiled_block(self, samples: int, airspeeds: FloatArray
                        ) -> tuple[FloatArray, FloatArray]:
        """Up to ``samples`` samples in the kernel, (states, outputs); stops before an event or
        a failing sample."""
        from . import compilation, kernel

        km = self._kernel_model()
        m = self.substeps
        h = 1.0 / (self.sample_rate * m)
        exc = _stage_excitation(self.system, self.start_time, self.sample_index * m,
                                samples * m, h)
        size = self.system.layout.size
        states = np.empty((samples, size))
        outputs = np.empty((samples, len(self.system.output_channels)))
        check_events = self.system.switching_functions(self.time, self.y).size > 0
        with compilation.compiling("single"):
            done, _status, crossings = kernel.integrate_block(
                km, np.ascontiguousarray(airspeeds[:samples]), self.y, h, m, samples, exc,
                check_events, self.limits.tip_deflection, self.limits.twist, states, outputs)
        self._crossings += crossings
        if done:
            self.y = states[done - 1].copy()
            self.sample_index += done
        return states[:done], outputs[:done]

    def restart(self, state: FloatArray | None = None) -> None:
        """Go on from ``state`` (default: the undeformed blade at rest) at the current sample,
        clearing a divergence (the rig's safety restart); the sample grid is unchanged."""
        y = self.system.zero_state() if state is None else np.array(state, dtype=float)
        if y.shape != (self.system.layout.size,) or not np.all(np.isfinite(y)):
            raise SimulationError("restart state must be finite, of the state's size")
        self.y = y
        self.diverged = False
        self.divergence_time = None
        self.message = "restarted"

    def _stop(self, t: float, reason: str) -> None:
        self.diverged = True
        self.divergence_time = t
        self.message = "diverged: " + reason

    @property
    def freeplay_crossings(self) -> int:
        """Band-edge events located so far."""
        return self._crossings


def simulate(system: BladeSystem, duration: float, *, sample_rate: float = 1000.0,
             substeps: int | None = None, initial_state: FloatArray | None = None,
             limits: DivergenceLimits | None = None, record_states: bool = False,
             backend: str = "numba", method: str = "exponential") -> SimulationResult:
    """Integrate ``system`` for ``duration`` seconds on the grid k/f_s, k = 0..K.

    The first sample is the initial state at t = 0.

    Raises
    ------
    SimulationError
        Bad duration, sample rate, substeps or initial state. A divergence is *not* an error:
        it is reported in the result (``status == "diverged"``).
    """
    if not (math.isfinite(duration) and duration > 0.0):
        raise SimulationError(f"duration={duration!r} s must be finite and > 0")
    integrator = Integrator(system, sample_rate=sample_rate, substeps=substeps,
                            initial_state=initial_state, limits=limits, backend=backend,
                            method=method)
    y0 = integrator.y.copy()
    samples = int(round(duration * sample_rate))
    start = _time.perf_counter()
    t, out, exc, states = integrator.advance(samples, record_states=record_states)
    wall = _time.perf_counter() - start
    lateral0 = system.excitation.lateral_at(0.0)
    exc0 = np.array([[system.excitation.pitch_at(0.0), lateral0[0], lateral0[2]]])
    status = "diverged" if integrator.diverged else "completed"
    message = integrator.message if integrator.diverged else (
        f"completed {samples} samples ({duration:g} s) at {sample_rate:g} Hz")
    return SimulationResult(
        time=np.concatenate([[0.0], t]),
        outputs=np.vstack([system.outputs(y0)[None, :], out]),
        channels=list(system.output_channels),
        excitation=np.vstack([exc0, exc]),
        states=None if states is None else np.vstack([y0[None, :], states]),
        status=status,
        divergence_time=integrator.divergence_time,
        message=message,
        freeplay_crossings=integrator.freeplay_crossings,
        wall_time=wall,
        final_state=integrator.y.copy(),
        sample_rate=sample_rate,
        substeps=integrator.substeps,
    )




#: numba's default threading layer (workqueue) aborts the process if two Python threads launch
#: parallel kernels at once: ensembles from several threads take turns.
_ENSEMBLE_LOCK = threading.Lock()


@dataclass
class EnsembleResult:
    """Samples of M trajectories of one model (:func:`simulate_ensemble`).

    Attributes
    ----------
    time : (K,) sample times [s], k/f_s from 0 (shared).
    outputs : (M, K, C) measured channels, named by ``channels``; a trajectory that diverged
        holds NaN after its last valid sample (``valid_samples``).
    airspeeds : (M,) [m/s].
    status : M strings, ``"completed"`` or ``"diverged"``.
    messages : M human-readable reasons.
    divergence_times : (M,) [s], NaN where completed.
    valid_samples : (M,) samples of each trajectory that are valid (K where completed).
    freeplay_crossings : (M,) band-edge events located.
    final_states : (M, 6N+7NN) the last valid state of each trajectory.
    wall_time : seconds of wall clock spent integrating.
    """

    time: FloatArray
    outputs: FloatArray
    channels: list[str]
    airspeeds: FloatArray
    status: list[str]
    messages: list[str]
    divergence_times: FloatArray
    valid_samples: NDArray[np.int64]
    freeplay_crossings: NDArray[np.int64]
    final_states: FloatArray
    wall_time: float
    sample_rate: float
    substeps: int

    def channel(self, name: str) -> FloatArray:
        """One output channel of every trajectory, (M, K)."""
        try:
            return self.outputs[:, :, self.channels.index(name)]
        except ValueError:
            raise KeyError(f"no channel {name!r}; channels are {self.channels}") from None

    @property
    def trajectory_seconds_per_second(self) -> float:
        """Simulated seconds summed over the trajectories, per wall second."""
        simulated = float(np.sum(self.valid_samples - 1)) / self.sample_rate
        return simulated / self.wall_time if self.wall_time > 0 else math.inf


def simulate_ensemble(system: BladeSystem, duration: float, *, airspeeds: FloatArray,
                      initial_states: FloatArray | None = None, sample_rate: float = 1000.0,
                      substeps: int | None = None, limits: DivergenceLimits | None = None,
                      method: str = "exponential") -> EnsembleResult:
    """M trajectories of ``system`` at the airspeeds ``airspeeds`` (M,) from ``initial_states``
    (M, 6N+7NN; default the undeformed blade at rest), in the compiled ensemble kernel
    (:mod:`blade_sim.kernel_ensemble`: vectorised across trajectories, batches on all cores).

    Each trajectory is the run :func:`simulate` gives for that airspeed and initial state, to
    round-off (tested); the system's setting angle, excitation and model are shared. A
    divergence stops that trajectory only.

    Raises
    ------
    SimulationError
        Bad duration, sample rate, substeps, airspeeds or initial states.
    """
    import numba

    from . import compilation, kernel, kernel_ensemble

    if not (math.isfinite(duration) and duration > 0.0):
        raise SimulationError(f"duration={duration!r} s must be finite and > 0")
    if not (math.isfinite(sample_rate) and sample_rate > 0.0):
        raise SimulationError(f"sample_rate={sample_rate!r} Hz must be finite and > 0")
    speeds = np.array(airspeeds, dtype=float).reshape(-1)
    if speeds.size == 0 or not np.all(np.isfinite(speeds)) or np.any(speeds < 0.0):
        raise SimulationError(f"airspeeds must be finite and >= 0 m/s, got {airspeeds!r}")
    if system.aerodynamics_on and np.any(speeds == 0.0):
        raise SimulationError("airspeeds of 0 m/s need aerodynamics off in an ensemble "
                              "(OperatingPoint(aerodynamics=False))")
    size = system.layout.size
    if initial_states is None:
        states = np.tile(system.zero_state(), (speeds.size, 1))
    else:
        states = np.array(initial_states, dtype=float)
        if states.shape != (speeds.size, size):
            raise SimulationError(f"initial_states has shape {states.shape}, expected "
                                  f"({speeds.size}, {size})")
        if not np.all(np.isfinite(states)):
            raise SimulationError("initial_states contains NaN or inf")
    _check_method(method)
    substeps = substeps if substeps is not None else default_substeps(system, sample_rate, method)
    if substeps < 1:
        raise SimulationError(f"substeps={substeps!r} must be >= 1")
    limits = limits or DivergenceLimits()
    try:
        km = kernel.pack(system, method=method)
    except ValueError as exc:
        raise SimulationError(str(exc)) from None
    samples = int(round(duration * sample_rate))
    count = speeds.size
    channels = list(system.output_channels)
    outputs = np.full((count, samples + 1, len(channels)), np.nan)
    outputs[:, 0] = states @ system._output_matrix.T  # noqa: SLF001
    status = np.zeros(count, dtype=np.int64)
    valid = np.ones(count, dtype=np.int64)
    crossings = np.zeros(count, dtype=np.int64)
    h = 1.0 / (sample_rate * substeps)
    check_events = system.switching_functions(0.0, states[0]).size > 0
    batch = kernel_ensemble.batch_width(count, numba.get_num_threads())
    start = _time.perf_counter()
    position = 0
    while position < samples and np.any(status == kernel.STATUS_DONE):
        block = min(_BLOCK_SAMPLES, samples - position)
        stage_inputs = _stage_excitation(system, 0.0, position * substeps, block * substeps, h)
        block_out = np.empty((count, block, len(channels)))
        done = np.zeros(count, dtype=np.int64)
        with _ENSEMBLE_LOCK, compilation.compiling("ensemble"):
            kernel_ensemble.integrate_ensemble_block(
                km, speeds, states, h, substeps, block, stage_inputs, check_events,
                limits.tip_deflection, limits.twist, block_out, status, done, crossings, batch)
        for m in range(count):
            if done[m]:
                outputs[m, valid[m]:valid[m] + done[m]] = block_out[m, :done[m]]
                valid[m] += done[m]
        position += block
    wall = _time.perf_counter() - start
    reasons = {kernel.STATUS_NONFINITE: "the state became non-finite",
               kernel.STATUS_LIMIT: "the measured amplitude exceeded the divergence limits",
               kernel.STATUS_EVENT: "more than 16 freeplay crossings in one substep"}
    names, messages = [], []
    divergence_times = np.full(count, np.nan)
    for m in range(count):
        if status[m] == kernel.STATUS_DONE:
            names.append("completed")
            messages.append(f"completed {samples} samples ({duration:g} s) at {sample_rate:g} Hz")
        else:
            t_fail = valid[m] / sample_rate
            divergence_times[m] = t_fail
            names.append("diverged")
            messages.append(f"diverged: {reasons[int(status[m])]} at t = {t_fail:.4f} s")
    return EnsembleResult(
        time=np.arange(samples + 1) / sample_rate, outputs=outputs, channels=channels,
        airspeeds=speeds, status=names, messages=messages, divergence_times=divergence_times,
        valid_samples=valid, freeplay_crossings=crossings, final_states=states,
        wall_time=wall, sample_rate=sample_rate, substeps=substeps)
