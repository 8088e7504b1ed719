"""The blade structure in Galerkin form: Eqs. (1)-(3) → (11)-(13), physics.md §3.

Generalised coordinates q = [V₁..V_N, W₁..W_N, Φ₁..Φ_N] with v = R ΣV_jψ_j, w = R ΣW_jψ_j,
φ = ΣΦ_jΘ_j (Eq. 10). The Galerkin weights are Rψ_i (lag, flap) and Θ_i (torsion), so every
generalised force is in joules per unit coordinate and the energy is

.. math:: T = \\tfrac12 \\dot q^T M \\dot q,\\qquad
          U = \\tfrac12 q^T K q + \\frac{EI_2-EI_1}{R}\\sum_{ijk}K_{ijk}\\Phi_iV_jW_k + V_k,

with the kinetic energy ½∫m[v̇² + ẇ² + 2eẇφ̇ + K_m²φ̇²]dx, the gravity potential V_mg of the
paper (compressive, vertical blade), and the cubic Hodges-Dowell term (EI₂−EI₁)φv''w'' whose
variations give the β-terms of Eqs. (11)-(13) ("type 1"; dropped for "type 0"). Dividing the
rows by mR³ recovers the paper's nondimensional coefficients (ω², D_ij, ēE_ij, βK_ijk).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg
from numpy.typing import NDArray

from .modes import BendingModes, GalerkinIntegrals, TorsionModes, galerkin_integrals
from .params import BladeModel
from .root import RootSpring

__all__ = ["StructuralModel", "NaturalFrequencies"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class NaturalFrequencies:
    """Natural frequencies [Hz] of the in-vacuo structure, ascending within each group."""

    lag: FloatArray
    flap: FloatArray
    torsion: FloatArray
    coupled: FloatArray


class StructuralModel:
    """Mass, stiffness, damping and geometric nonlinearity of the blade (no aerodynamics).

    Parameters
    ----------
    model : BladeModel
        The validated blade file.
    geometric_nonlinearity : bool
        True for the paper's "type 1" (β-terms of Eqs. 11-13), False for "type 0".
    """

    def __init__(self, model: BladeModel, *, geometric_nonlinearity: bool = True) -> None:
        self.model = model
        self.geometric_nonlinearity = geometric_nonlinearity
        bl, root, disc = model.blade, model.root, model.discretisation
        n = disc.modes
        self.n = n
        self.span = bl.span
        self.bending = BendingModes.first(n)
        if root.condition == "clamped":
            self.torsion = TorsionModes.clamped(n)
        elif disc.torsion_basis == "free_root":
            self.torsion = TorsionModes.free_root(n)
        else:
            ratio = root.pitch_stiffness * bl.span / bl.torsional_stiffness
            self.torsion = TorsionModes.spring(n, ratio)
        self.spring = RootSpring.from_parameters(root) if root.condition == "spring" else None
        self.integrals: GalerkinIntegrals = galerkin_integrals(self.bending, self.torsion)
        g = self.integrals

        m, R = bl.mass_per_length, bl.span
        v, w, p = self.blocks
        mass = np.zeros((3 * n, 3 * n))
        mass[v, v] = m * R**3 * g.bending_mass
        mass[w, w] = m * R**3 * g.bending_mass
        mass[w, p] = m * bl.mass_centroid_offset * R**2 * g.coupling
        mass[p, w] = mass[w, p].T
        mass[p, p] = m * bl.mass_radius_of_gyration**2 * R * g.torsion_mass
        self.mass = mass

        gravity = model.environment.gravitational_acceleration if model.environment.gravity else 0.0
        geometric_gravity = m * gravity * R**2 * g.bending_gravity
        stiffness = np.zeros_like(mass)
        stiffness[v, v] = bl.lag_bending_stiffness / R * g.bending_stiffness - geometric_gravity
        stiffness[w, w] = bl.flap_bending_stiffness / R * g.bending_stiffness - geometric_gravity
        stiffness[p, p] = bl.torsional_stiffness / R * g.torsion_stiffness
        #: b_i = Θ_i(0) embedded in a 3N vector (root pitch φ_r = root_vector · q).
        self.root_vector = np.zeros(3 * n)
        self.root_vector[p] = g.torsion_root if self.spring is not None else 0.0
        if self.spring is not None:
            stiffness += self.spring.stiffness * np.outer(self.root_vector, self.root_vector)
        self.stiffness = stiffness
        #: (EI₂ − EI₁)/R: the coefficient of K_ijk Φ_i V_j W_k in the potential [J].
        self.geometric_coefficient = (bl.lag_bending_stiffness - bl.flap_bending_stiffness) / R
        self.damping = self._modal_damping(bl.structural_damping_ratio)

    # ------------------------------------------------------------------------------------------
    @property
    def blocks(self) -> tuple[slice, slice, slice]:
        """Slices of (V, W, Φ) in q."""
        n = self.n
        return slice(0, n), slice(n, 2 * n), slice(2 * n, 3 * n)

    def modal_basis(self) -> tuple[FloatArray, FloatArray]:
        """(ω [rad/s], X): the in-vacuo modes of (K, M), mass-normalised (Xᵀ M X = I), with the
        root spring engaged. ω is NaN for a mode with K-eigenvalue ≤ 0 (a statically unstable
        structure, e.g. gravity beyond buckling)."""
        lam, vec = scipy.linalg.eigh(self.stiffness, self.mass)
        omega = np.where(lam > 0.0, np.sqrt(np.abs(lam)), np.nan)
        return omega, vec

    def _modal_damping(self, zeta: float) -> FloatArray:
        """C = M X diag(2ζω) Xᵀ M with mass-normalised modes X of (K, M)."""
        if zeta == 0.0:
            return np.zeros_like(self.mass)
        omega, vec = self.modal_basis()
        omega = np.nan_to_num(omega)
        mx = self.mass @ vec
        return mx @ np.diag(2.0 * zeta * omega) @ mx.T

    def geometric_force(self, q: FloatArray) -> FloatArray:
        """∂/∂q of the cubic term (EI₂−EI₁)/R ΣK_ijkΦ_iV_jW_k; zero for type 0."""
        out = np.zeros(3 * self.n)
        if not self.geometric_nonlinearity:
            return out
        v, w, p = self.blocks
        k = self.integrals.geometric
        c = self.geometric_coefficient
        out[v] = c * np.einsum("ijk,i,k->j", k, q[p], q[w])
        out[w] = c * np.einsum("ijk,i,j->k", k, q[p], q[v])
        out[p] = c * np.einsum("ijk,j,k->i", k, q[v], q[w])
        return out

    def geometric_potential(self, q: FloatArray) -> float:
        """The cubic strain energy (EI₂−EI₁)/R ΣK_ijkΦ_iV_jW_k [J]; zero for type 0."""
        if not self.geometric_nonlinearity:
            return 0.0
        v, w, p = self.blocks
        return float(self.geometric_coefficient
                     * np.einsum("ijk,i,j,k->", self.integrals.geometric, q[p], q[v], q[w]))

    def root_twist(self, q: FloatArray, support_pitch: float = 0.0) -> float:
        """Spring twist Δ = φ(0) − θ [rad]."""
        return float(self.root_vector @ q) - support_pitch

    def energy(self, q: FloatArray, qdot: FloatArray, support_pitch: float = 0.0) -> float:
        """Total structural energy T + U [J], including the freeplay spring law."""
        kinetic = 0.5 * qdot @ self.mass @ qdot
        linear = self.stiffness
        root = 0.0
        if self.spring is not None:
            linear = linear - self.spring.stiffness * np.outer(self.root_vector, self.root_vector)
            root = float(self.spring.potential(self.root_twist(q, support_pitch)))
        return float(kinetic + 0.5 * q @ linear @ q + self.geometric_potential(q) + root)

    def natural_frequencies(self) -> NaturalFrequencies:
        """In-vacuo natural frequencies [Hz]: per direction (uncoupled) and fully coupled.

        The uncoupled values are what Table 1 quotes (flap ω_z, lag ω_y); the inertial
        flap-torsion coupling of a CG offset e shifts the coupled ones.
        """
        def hz(k: FloatArray, m: FloatArray) -> FloatArray:
            lam = scipy.linalg.eigh(k, m, eigvals_only=True)
            return np.sign(lam) * np.sqrt(np.abs(lam)) / (2.0 * np.pi)

        v, w, p = self.blocks
        k, m = self.stiffness, self.mass
        return NaturalFrequencies(
            lag=hz(k[v, v], m[v, v]), flap=hz(k[w, w], m[w, w]), torsion=hz(k[p, p], m[p, p]),
            coupled=hz(k, m))
