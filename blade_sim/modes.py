"""Mode shapes (Eq. 10) and the Galerkin integrals of physics.md §3 by quadrature.

Bending (flap and lag share the shapes): clamped-free beam modes

.. math:: \\psi_j(\\bar x)=\\cosh\\beta_j\\bar x-\\cos\\beta_j\\bar x
          -\\sigma_j(\\sinh\\beta_j\\bar x-\\sin\\beta_j\\bar x),\\qquad \\cos\\beta\\cosh\\beta=-1,

evaluated in a cancellation-free form so that high modes stay accurate.

Torsion, by root condition (physics.md §3.1):

* clamped: :math:`\\Theta_j=\\sqrt2\\sin\\lambda_j\\bar x`, :math:`\\lambda_j=(2j-1)\\pi/2`;
* spring (the linear normal modes of model II): :math:`\\Theta_j=\\cos\\kappa_j(1-\\bar x)/n_j` with
  :math:`\\kappa\\tan\\kappa=K_\\phi R/GJ` and :math:`n_j^2=\\tfrac12+\\sin 2\\kappa_j/(4\\kappa_j)`;
* free root (a Ritz basis for freeplay): :math:`\\Theta_1=1`, :math:`\\Theta_j=\\sqrt2\\cos(j-1)\\pi\\bar x`.

All shapes are normalised to :math:`\\int_0^1\\Theta_i\\Theta_j\\,d\\bar x=\\delta_{ij}` (and the same for ψ).
Every function of the span takes the nondimensional station :math:`\\bar x=x/R`.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

__all__ = [
    "BendingModes",
    "GalerkinIntegrals",
    "TorsionModes",
    "cantilever_eigenvalues",
    "galerkin_integrals",
    "spring_torsion_eigenvalues",
]

FloatArray = NDArray[np.float64]

#: Gauss-Legendre points used for every Galerkin integral (exact for polynomials of degree 191;
#: the integrands of mode 8 oscillate about 50 rad over the span).
QUADRATURE_POINTS = 96


def cantilever_eigenvalues(n: int) -> FloatArray:
    """First ``n`` roots of cos β cosh β = -1 (clamped-free beam), β₁ = 1.875104..."""
    roots = []
    for j in range(1, n + 1):
        f = lambda b: np.cos(b) + 1.0 / np.cosh(b)  # noqa: E731  same roots, bounded
        roots.append(brentq(f, (j - 1) * np.pi + 0.1, j * np.pi - 0.1, xtol=1e-15, rtol=1e-15))
    return np.array(roots)


def spring_torsion_eigenvalues(n: int, stiffness_ratio: float) -> FloatArray:
    """First ``n`` roots κ of κ tan κ = K_φ R / GJ (torsion with a root spring, free tip)."""
    if stiffness_ratio <= 0.0:
        raise ValueError(f"stiffness_ratio={stiffness_ratio} must be > 0")
    roots = []
    for j in range(n):
        lo, hi = j * np.pi, j * np.pi + 0.5 * np.pi
        f = lambda k: k * np.sin(k) - stiffness_ratio * np.cos(k)  # noqa: E731  κ tan κ = s
        roots.append(brentq(f, lo + 1e-14, hi - 1e-14, xtol=1e-15, rtol=1e-15))
    return np.array(roots)


@dataclass(frozen=True)
class BendingModes:
    """Clamped-free bending modes ψ_j with ψ_j'''' = β_j⁴ ψ_j (derivatives in x̄)."""

    beta: FloatArray

    @classmethod
    def first(cls, n: int) -> BendingModes:
        """The first ``n`` cantilever modes."""
        return cls(cantilever_eigenvalues(n))

    @property
    def count(self) -> int:
        """Number of modes N."""
        return self.beta.size

    def values(self, x: FloatArray | float, order: int = 0) -> FloatArray:
        """d^order ψ_j / d x̄^order at stations ``x``; shape ``(len(x), N)``."""
        x = np.atleast_1d(np.asarray(x, dtype=float))[:, None]
        b = self.beta[None, :]
        sigma = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
        # (1 - σ) e^{βx}/2, written without the cancellation of cosh - σ sinh:
        scaled_denominator = 0.5 * (1.0 - np.exp(-2.0 * b)) + np.sin(b) * np.exp(-b)
        one_minus_sigma_term = (
            0.5 * np.exp(b * (x - 1.0)) * (np.sin(b) - np.cos(b) - np.exp(-b)) / scaled_denominator)
        growing = one_minus_sigma_term
        decaying = 0.5 * (1.0 + sigma) * np.exp(-b * x) * (-1.0) ** order
        shift = 0.5 * np.pi * order
        trig = -np.cos(b * x + shift) + sigma * np.sin(b * x + shift)
        return b**order * (growing + decaying + trig)


@dataclass(frozen=True)
class TorsionModes:
    """Torsion shapes Θ_j with Θ_j'' = -λ_j² Θ_j, for one root condition.

    Attributes
    ----------
    kind : {"clamped", "spring", "free_root"}
    wavenumber : ndarray
        λ_j (dimensionless, per unit x̄). For the spring modes λ_j = κ_j.
    """

    kind: str
    wavenumber: FloatArray

    @classmethod
    def clamped(cls, n: int) -> TorsionModes:
        """Clamped root, free tip."""
        return cls("clamped", (2.0 * np.arange(1, n + 1) - 1.0) * 0.5 * np.pi)

    @classmethod
    def spring(cls, n: int, stiffness_ratio: float) -> TorsionModes:
        """Root pitch spring K_φ with ``stiffness_ratio`` = K_φ R / GJ, free tip."""
        return cls("spring", spring_torsion_eigenvalues(n, stiffness_ratio))

    @classmethod
    def free_root(cls, n: int) -> TorsionModes:
        """Free-free Ritz basis (rigid pitch plus cosines); the root spring enters explicitly."""
        return cls("free_root", np.arange(n) * np.pi)

    @property
    def count(self) -> int:
        """Number of modes N."""
        return self.wavenumber.size

    def values(self, x: FloatArray | float, order: int = 0) -> FloatArray:
        """d^order Θ_j / d x̄^order at stations ``x``; shape ``(len(x), N)``."""
        x = np.atleast_1d(np.asarray(x, dtype=float))[:, None]
        k = self.wavenumber[None, :]
        shift = 0.5 * np.pi * order
        if self.kind == "clamped":
            return np.sqrt(2.0) * k**order * np.sin(k * x + shift)
        if self.kind == "spring":
            norm = np.sqrt(0.5 + np.sin(2.0 * k) / (4.0 * k))
            # d^n/dx^n cos(k(1-x)) = (-k)^n cos(k(1-x) + nπ/2)
            return (-k) ** order * np.cos(k * (1.0 - x) + shift) / norm
        if self.kind == "free_root":
            scale = np.where(k == 0.0, 1.0, np.sqrt(2.0))
            return scale * k**order * np.cos(k * x + shift)
        raise ValueError(f"unknown torsion mode kind {self.kind!r}")


@dataclass(frozen=True)
class GalerkinIntegrals:
    """The integrals of physics.md §3.2 (all over x̄ ∈ [0, 1]).

    Attributes
    ----------
    bending_mass : ∫ψ_iψ_j (= δ_ij)
    bending_stiffness : ∫ψ_i''ψ_j'' (= β_j⁴ δ_ij)
    bending_gravity : ∫(1-x̄)ψ_i'ψ_j' (D_ij without g/R)
    torsion_mass : ∫Θ_iΘ_j (= δ_ij)
    torsion_stiffness : ∫Θ_i'Θ_j' (= λ_j² δ_ij)
    coupling : E_ij = ∫ψ_iΘ_j
    geometric : K_ijk = ∫Θ_i ψ_j'' ψ_k'' (first index torsion)
    bending_mean : A_i = ∫ψ_i
    torsion_mean : B_i = ∫Θ_i
    torsion_root : b_i = Θ_i(0)
    """

    bending_mass: FloatArray
    bending_stiffness: FloatArray
    bending_gravity: FloatArray
    torsion_mass: FloatArray
    torsion_stiffness: FloatArray
    coupling: FloatArray
    geometric: FloatArray
    bending_mean: FloatArray
    torsion_mean: FloatArray
    torsion_root: FloatArray


@lru_cache(maxsize=16)
def gauss_legendre(points: int) -> tuple[FloatArray, FloatArray]:
    """Gauss–Legendre nodes and weights on [−1, 1], cached and read-only: numpy computes them
    by an eigenvalue problem (≈ 3 ms for 96 points), which used to dominate building a system."""
    nodes, weights = np.polynomial.legendre.leggauss(points)
    nodes.setflags(write=False)
    weights.setflags(write=False)
    return nodes, weights


def galerkin_integrals(bending: BendingModes, torsion: TorsionModes,
                       points: int = QUADRATURE_POINTS) -> GalerkinIntegrals:
    """Compute every Galerkin integral by Gauss-Legendre quadrature (any N)."""
    nodes, weights = gauss_legendre(points)
    x = 0.5 * (nodes + 1.0)
    w = 0.5 * weights
    psi, dpsi, ddpsi = (bending.values(x, k) for k in (0, 1, 2))
    th, dth = torsion.values(x, 0), torsion.values(x, 1)

    def inner(a: FloatArray, b: FloatArray, weight: FloatArray = w) -> FloatArray:
        return np.einsum("q,qi,qj->ij", weight, a, b)

    return GalerkinIntegrals(
        bending_mass=inner(psi, psi),
        bending_stiffness=inner(ddpsi, ddpsi),
        bending_gravity=inner(dpsi, dpsi, w * (1.0 - x)),
        torsion_mass=inner(th, th),
        torsion_stiffness=inner(dth, dth),
        coupling=inner(psi, th),
        geometric=np.einsum("q,qi,qj,qk->ijk", w, th, ddpsi, ddpsi),
        bending_mean=w @ psi,
        torsion_mean=w @ th,
        torsion_root=torsion.values(0.0)[0],
    )
