"""The assembled aeroelastic system, Eq. (20): M(y) ẏ = f(y, t) with 6N + 7NN states.

State vector (block layout; the paper's Eq. 19 interleaves the same states per mode)::

    y = [ V(N), W(N), Φ(N),  V̇(N), Ẇ(N), Φ̇(N),  aero(7 × NN) ]

with the per-strip aero states C_lγ, C_lb, Ċ_lb, C_db, Ċ_db, C_mb, Ċ_mb (:mod:`blade_sim.aero`),
stored row-major as a (7, NN) block.

Strip loads (Eq. 5): dF_w = dL − (φ_λ−θ₀)dD, dF_v = −dD − (φ_λ−θ₀)dL, dM_x = dM₀ + d_ac dF_w,
with dL = ½ρcU²C_l, dD = ½ρcU²C_d, dM₀ = ½ρc²U²C_m and α = θ₀ + φ − φ_λ. They are projected on
the Galerkin weights Rψ_i (lag, flap) and Θ_i (torsion) with strip widths Δ_l R (Eqs. 11-13).
Apparent-mass terms make the loads depend on the accelerations, hence the state-dependent M(y).
The right-hand side solves that dependence exactly with a 3N × 3N linear solve per evaluation.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from . import equations
from .aero import AERO_STATES_PER_STRIP, OneraCoefficients, StripAerodynamics, inflow_angle
from .errors import SimulationError
from .excitation import Excitation
from .modes import gauss_legendre
from .params import BladeModel
from .structure import StructuralModel

__all__ = ["BladeSystem", "OperatingPoint", "StateLayout", "OUTPUT_CHANNELS"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class _AeroContext:
    """Strip quantities needed for the aero-state rates once q̈ is known."""

    alpha: FloatArray
    alpha_dot0: FloatArray
    j_alpha: FloatArray
    phi_dot: FloatArray
    states: FloatArray


@dataclass(frozen=True)
class OperatingPoint:
    """Test conditions that are not properties of the blade.

    Attributes
    ----------
    airspeed : float
        Free-stream U [m/s]; 0 means wind off (no aerodynamic loads at all).
    setting_angle : float
        θ₀ [rad], the root setting ("initial pitch angle") of the blade.
    geometric_nonlinearity : bool
        True = the paper's type 1, False = type 0.
    stall : bool
        True = full ONERA with the stall equations (Case B); False = attached flow (Case A).
    aerodynamics : bool
        False removes every aerodynamic load (in-vacuo checks).
    """

    airspeed: float = 0.0
    setting_angle: float = 0.0
    geometric_nonlinearity: bool = True
    stall: bool = True
    aerodynamics: bool = True

    def __post_init__(self) -> None:
        if not np.isfinite(self.airspeed) or self.airspeed < 0.0:
            raise SimulationError(f"airspeed={self.airspeed!r} m/s must be finite and >= 0")
        if not np.isfinite(self.setting_angle) or abs(self.setting_angle) > np.pi / 2:
            raise SimulationError(f"setting_angle={self.setting_angle!r} rad must be within ±π/2")


@dataclass(frozen=True)
class StateLayout:
    """Index map of the state vector."""

    modes: int
    strips: int

    @property
    def size(self) -> int:
        """6N + 7NN."""
        return 6 * self.modes + AERO_STATES_PER_STRIP * self.strips

    @property
    def displacements(self) -> slice:
        """q = [V, W, Φ]."""
        return slice(0, 3 * self.modes)

    @property
    def velocities(self) -> slice:
        """q̇ = [V̇, Ẇ, Φ̇]."""
        return slice(3 * self.modes, 6 * self.modes)

    @property
    def aero(self) -> slice:
        """The (7, NN) aero block, flattened."""
        return slice(6 * self.modes, self.size)

    def names(self) -> list[str]:
        """Human-readable name of every state."""
        n = self.modes
        out = [f"{s}{j + 1}" for s in ("V", "W", "Phi") for j in range(n)]
        out += [f"d{s}{j + 1}" for s in ("V", "W", "Phi") for j in range(n)]
        aero = ("C_lgamma", "C_lb", "dC_lb", "C_db", "dC_db", "C_mb", "dC_mb")
        out += [f"{a}[{l + 1}]" for a in aero for l in range(self.strips)]
        return out


#: Measured channels produced by :meth:`BladeSystem.outputs` (SI; strains are dimensionless).
OUTPUT_CHANNELS = (
    "tip_lag",            # v_t [m], positive toward the leading edge
    "tip_flap",           # w_t [m], positive in the lift direction
    "tip_twist",          # φ_t = φ(R) [rad], total pitch at the tip about θ₀ (φ_r + φ_te)
    "root_pitch",         # φ_r = φ(0) [rad] (RVDT on the pitch axis), about θ₀
    "tip_elastic_twist",  # φ_te = φ_t − φ_r [rad]
    "tip_lag_rate",       # v̇_t [m/s]
    "tip_flap_rate",      # ẇ_t [m/s]
    "tip_twist_rate",     # φ̇_t [rad/s]
    "root_pitch_rate",    # φ̇_r [rad/s]
)


def output_channel_names(instruments: Any) -> list[str]:
    """The measured channels of a blade with these instruments, in :meth:`BladeSystem.outputs`
    order: :data:`OUTPUT_CHANNELS`, then the flap, lag and torsion strain gauges by station."""
    return [*OUTPUT_CHANNELS,
            *(f"strain_flap_r{x:.2f}" for x in instruments.bending_gauge_stations),
            *(f"strain_lag_r{x:.2f}" for x in instruments.bending_gauge_stations),
            *(f"strain_torsion_r{x:.2f}" for x in instruments.torsion_gauge_stations)]


class BladeSystem:
    """The blade, its root, the aerodynamics and the excitation at one operating point.

    Parameters
    ----------
    model : BladeModel
    operating_point : OperatingPoint
    excitation : Excitation, optional
        Cam pitch θ(t) and shake-table v_b(t); default at rest.

    Notes
    -----
    ``airspeed`` may be changed between integration calls (a tunnel ramp); it is read at every
    right-hand-side evaluation.
    """

    def __init__(self, model: BladeModel, operating_point: OperatingPoint | None = None,
                 excitation: Excitation | None = None) -> None:
        op = operating_point or OperatingPoint()
        self.model = model
        self.operating_point = op
        self.excitation = excitation or Excitation()
        if self.excitation.pitch is not None and model.root.condition != "spring":
            raise SimulationError("pitch-cam excitation needs a spring root (root.condition: spring)")
        self.structure = StructuralModel(model, geometric_nonlinearity=op.geometric_nonlinearity)
        st = self.structure
        n, nn = st.n, model.discretisation.strips
        self.layout = StateLayout(n, nn)
        self.airspeed = op.airspeed
        self.setting_angle = op.setting_angle
        self.aerodynamics_on = op.aerodynamics

        bl = model.blade
        R = bl.span
        if model.discretisation.strip_rule == "midpoint":
            stations = (np.arange(nn) + 0.5) / nn
            widths = np.full(nn, 1.0 / nn)
        else:
            nodes, weights = gauss_legendre(nn)
            stations, widths = 0.5 * (nodes + 1.0), 0.5 * weights
        self.strip_stations = stations
        self.strip_widths = widths
        self._psi = st.bending.values(stations)      # (NN, N)
        self._theta = st.torsion.values(stations)    # (NN, N)
        # Projections of strip loads per unit span onto the generalised forces (N × NN).
        self._project_bending = R * R * (self._psi * widths[:, None]).T
        self._project_torsion = R * (self._theta * widths[:, None]).T

        self.aero = StripAerodynamics(OneraCoefficients.from_model(model), model.airfoil,
                                      bl.semichord, stall=op.stall)
        self._inflow = model.onera.inflow_angle
        self._lateral_inertia = np.zeros(3 * n)
        self._lateral_inertia[: n] = -bl.mass_per_length * R**2 * st.integrals.bending_mean
        self._root = st.root_vector
        self._spring = st.spring
        self._structural_lu = scipy.linalg.lu_factor(st.mass)
        self._output_matrix = self._build_output_matrix()

    # ------------------------------------------------------------------------------------------
    # Right-hand side
    # ------------------------------------------------------------------------------------------

    def _structural_forces(self, t: float, q: FloatArray, qdot: FloatArray) -> FloatArray:
        """Every generalised force that does not depend on the accelerations, except aero."""
        st = self.structure
        force = -(st.stiffness @ q) - st.damping @ qdot - st.geometric_force(q)
        if self._spring is not None:
            theta = self.excitation.pitch_at(t)
            twist = float(self._root @ q) - theta
            # The linear spring K_φ b bᵀ q sits in the stiffness; add its support motion and the
            # freeplay/preload part of M_k (Eq. 4): the full root term is −b M_k(φ(0) − θ).
            force += self._root * (self._spring.stiffness * theta
                                   - self._spring.nonlinear_part(twist))
        if self.excitation.lateral is not None:
            force += self._lateral_inertia * self.excitation.lateral(t)[2]
        return force

    def _aero_active(self) -> bool:
        return self.aerodynamics_on and self.airspeed > 0.0

    def _affine_parts(self, t: float, y: FloatArray) -> tuple[FloatArray, FloatArray, _AeroContext | None]:
        """(M_eff, f, context): the structural rows read M_eff q̈ = f.

        M_eff = M_s − ∂Q_aero/∂q̈ (structural plus apparent mass), f = every other generalised
        force. ``context`` carries what the aero-state rates need once q̈ is known.
        """
        lay = self.layout
        q, qdot = y[lay.displacements], y[lay.velocities]
        force = self._structural_forces(t, q, qdot)
        if not self._aero_active():
            return self.structure.mass, force, None

        n = lay.modes
        R = self.model.blade.span
        chord = self.model.blade.chord
        d_ac = self.model.blade.aerodynamic_centre_offset
        U, theta0 = self.airspeed, self.setting_angle
        states = y[lay.aero].reshape(AERO_STATES_PER_STRIP, lay.strips)
        psi, th = self._psi, self._theta
        _vb, vb_dot, vb_ddot = self.excitation.lateral_at(t)

        vdot = R * (psi @ qdot[:n]) + vb_dot
        wdot = R * (psi @ qdot[n:2 * n]) - self.excitation.gust_at(t)
        phi = th @ q[2 * n:]
        phi_dot = th @ qdot[2 * n:]
        inflow, d_inflow_dw, d_inflow_dv = inflow_angle(self._inflow, wdot, vdot, U, theta0)
        # α̇ = α̇₀ + J_α q̈ and φ̈ = J_φ q̈ (rows: strips; columns: V̈, Ẅ, Φ̈)
        alpha, alpha_dot0 = equations.angle_of_attack.py_func(theta0, phi, phi_dot, inflow,
                                                             d_inflow_dv, vb_ddot)
        j_alpha = np.zeros((lay.strips, 3 * n))
        j_alpha[:, :n] = -(d_inflow_dv * R)[:, None] * psi
        j_alpha[:, n:2 * n] = -(d_inflow_dw * R)[:, None] * psi
        j_phi = np.zeros((lay.strips, 3 * n))
        j_phi[:, 2 * n:] = th

        base, d_alpha_dot, d_phi_ddot = self.aero.coefficient_parts(U, alpha, phi_dot, states)
        coeff0 = base + d_alpha_dot * alpha_dot0                       # (3, NN)
        coeff_grad = (d_alpha_dot[:, :, None] * j_alpha[None]
                      + d_phi_ddot[:, :, None] * j_phi[None])           # (3, NN, 3N)

        pressure = 0.5 * self.model.environment.air_density * U * U
        strip_loads = equations.strip_loads.py_func  # Eq. 5: (dF_v, dF_w, dM_x) per unit span
        fv0, fw0, mx0 = strip_loads(pressure, chord, d_ac, inflow, theta0, *coeff0)
        fv_g, fw_g, mx_g = strip_loads(pressure, chord, d_ac, inflow[:, None], theta0,
                                       *coeff_grad)
        pb, pt = self._project_bending, self._project_torsion
        force = force + np.concatenate([pb @ fv0, pb @ fw0, pt @ mx0])
        mass = self.structure.mass - np.vstack([pb @ fv_g, pb @ fw_g, pt @ mx_g])
        return mass, force, _AeroContext(alpha, alpha_dot0, j_alpha, phi_dot, states)

    def _aero_rates(self, context: _AeroContext | None, qddot: FloatArray) -> FloatArray:
        if context is None:
            return np.zeros(AERO_STATES_PER_STRIP * self.layout.strips)
        n = self.layout.modes
        alpha_dot = context.alpha_dot0 + context.j_alpha @ qddot
        phi_ddot = self._theta @ qddot[2 * n:]
        return self.aero.state_rates(self.airspeed, context.alpha, alpha_dot, context.phi_dot,
                                     phi_ddot, context.states).ravel()

    def accelerations(self, t: float, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """Structural accelerations q̈ and the aero-state rates at (t, y)."""
        mass, force, context = self._affine_parts(t, y)
        if context is None:
            qddot = scipy.linalg.lu_solve(self._structural_lu, force)
        else:
            qddot = np.linalg.solve(mass, force)
        return qddot, self._aero_rates(context, qddot)

    def rhs(self, t: float, y: FloatArray) -> FloatArray:
        """ẏ = M(y)⁻¹ f(y, t) (the explicit form integrated in time)."""
        qddot, aero_rates = self.accelerations(t, y)
        return np.concatenate([y[self.layout.velocities], qddot, aero_rates])

    def implicit_form(self, t: float, y: FloatArray) -> tuple[FloatArray, FloatArray]:
        """(M(y), f(y, t)) of Eq. 20, such that M(y) ẏ = f(y, t).

        Rows: q̇ = velocities (identity); M_eff q̈ = f (structural plus apparent mass); and the
        aero rows ẋ_a − (∂ẋ_a/∂q̈) q̈ = ẋ_a|_{q̈=0}, whose coupling to q̈ comes from α̇ and φ̈.
        The aero rates are affine in q̈, so the coupling block is exact.
        """
        lay = self.layout
        size, n3 = lay.size, 3 * lay.modes
        mass_eff, force, context = self._affine_parts(t, y)
        mass = np.eye(size)
        rhs = np.zeros(size)
        rhs[lay.displacements] = y[lay.velocities]
        mass[lay.velocities, lay.velocities] = mass_eff
        rhs[lay.velocities] = force
        rates0 = self._aero_rates(context, np.zeros(n3))
        rhs[lay.aero] = rates0
        for col in range(n3):
            unit = np.zeros(n3)
            unit[col] = 1.0
            mass[lay.aero, lay.velocities.start + col] = rates0 - self._aero_rates(context, unit)
        return mass, rhs

    # ------------------------------------------------------------------------------------------
    # Switching functions (freeplay) and outputs
    # ------------------------------------------------------------------------------------------

    def switching_functions(self, t: float, y: FloatArray) -> FloatArray:
        """Δ − Δ₋ and Δ − Δ₊: their zeros are the freeplay band edges (events of Eq. 4)."""
        if self._spring is None or self._spring.half_width == 0.0:
            return np.zeros(0)
        twist = float(self._root @ y[self.layout.displacements]) - self.excitation.pitch_at(t)
        lo, hi = self._spring.band
        return np.array([twist - lo, twist - hi])

    def _build_output_matrix(self) -> FloatArray:
        st, inst = self.structure, self.model.instruments
        n, R = st.n, self.model.blade.span
        lay = self.layout
        psi_tip = st.bending.values(1.0)[0]
        th_tip = st.torsion.values(1.0)[0]
        th_root = st.torsion.values(0.0)[0]
        rows: list[FloatArray] = []

        def row(disp: FloatArray | None = None, vel: FloatArray | None = None) -> None:
            r = np.zeros(lay.size)
            if disp is not None:
                r[lay.displacements] = disp
            if vel is not None:
                r[lay.velocities] = vel
            rows.append(r)

        def embed(block: int, vec: FloatArray) -> FloatArray:
            out = np.zeros(3 * n)
            out[block * n:(block + 1) * n] = vec
            return out

        tip_lag, tip_flap = embed(0, R * psi_tip), embed(1, R * psi_tip)
        tip_twist, root_pitch = embed(2, th_tip), embed(2, th_root)
        for displacement in (tip_lag, tip_flap, tip_twist, root_pitch, tip_twist - root_pitch):
            row(displacement)
        for velocity in (tip_lag, tip_flap, tip_twist, root_pitch):
            row(vel=velocity)
        self.output_channels = list(OUTPUT_CHANNELS)
        # Strain gauges: ε_flap = z w'', ε_lag = y v'', 45° torsion gauge ε = γ/2 = arm φ'/2.
        for station in inst.bending_gauge_stations:
            curvature = st.bending.values(station, 2)[0] / R  # per unit V or W
            row(embed(1, inst.flap_gauge_fibre_distance * curvature))
            self.output_channels.append(f"strain_flap_r{station:.2f}")
        for station in inst.bending_gauge_stations:
            curvature = st.bending.values(station, 2)[0] / R
            row(embed(0, inst.lag_gauge_fibre_distance * curvature))
            self.output_channels.append(f"strain_lag_r{station:.2f}")
        for station in inst.torsion_gauge_stations:
            twist_rate = st.torsion.values(station, 1)[0] / R
            row(embed(2, 0.5 * inst.torsion_gauge_shear_arm * twist_rate))
            self.output_channels.append(f"strain_torsion_r{station:.2f}")
        assert self.output_channels == output_channel_names(inst)
        return np.vstack(rows)

    def outputs(self, y: FloatArray) -> FloatArray:
        """Measured channels (see :attr:`output_channels`) for one state or a (K, size) array."""
        return y @ self._output_matrix.T

    # ------------------------------------------------------------------------------------------
    # Initial states
    # ------------------------------------------------------------------------------------------

    def zero_state(self) -> FloatArray:
        """The undeformed blade at rest with zero aero states."""
        return np.zeros(self.layout.size)

    def pluck_state(self, root_pitch: float) -> FloatArray:
        """Initial disturbance φ_r(0) (the paper's pluck): uniform twist, exact root value.

        A root rotated against the spring with a free tip holds a uniform twist; its Galerkin
        projection Φ_j ∝ B_j = ∫Θ_j is scaled so that Σ b_jΦ_j = φ_r(0) exactly.
        """
        st = self.structure
        if st.spring is None:
            raise SimulationError("a pluck needs a spring root")
        y = self.zero_state()
        shape = st.integrals.torsion_mean
        b = st.integrals.torsion_root
        y[2 * st.n:3 * st.n] = root_pitch * shape / float(b @ shape)
        return y
