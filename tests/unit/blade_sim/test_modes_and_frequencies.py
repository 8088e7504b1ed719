"""Mode shapes, Galerkin integrals and natural frequencies against closed forms.

References: clamped-free beam ω_j = β_j² √(EI/(mR⁴)) with cos β cosh β = −1 (β₁ = 1.8751040687,
Blevins, *Formulas for natural frequency and mode shape*, Table 8-1); uniform torsion with a root
spring κ tan κ = K_φR/GJ, ω = (κ/R)√(GJ/(mK_m²)); clamped torsion ω_j = (2j−1)π/(2R)√(GJ/(mK_m²)).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from blade_sim.modes import BendingModes, TorsionModes, galerkin_integrals
from blade_sim.structure import StructuralModel

# Blevins Table 8-1 (clamped-free): β_j R
BLEVINS_BETA = [1.87510407, 4.69409113, 7.85475744, 10.99554073, 14.13716839]


def _hz(omega: float) -> float:
    return omega / (2 * math.pi)


def test_cantilever_eigenvalues_match_blevins():
    np.testing.assert_allclose(BendingModes.first(5).beta, BLEVINS_BETA, rtol=1e-8)


def test_bending_modes_are_orthonormal_with_tip_value_two():
    modes = BendingModes.first(8)
    g = galerkin_integrals(modes, TorsionModes.clamped(8))
    np.testing.assert_allclose(g.bending_mass, np.eye(8), atol=1e-10)
    np.testing.assert_allclose(g.bending_stiffness, np.diag(modes.beta**4), rtol=1e-9, atol=1e-6)
    np.testing.assert_allclose(np.abs(modes.values(1.0)[0]), 2.0, rtol=1e-9)
    # Clamped root: ψ(0) = ψ'(0) = 0; free tip: ψ''(1) = ψ'''(1) = 0.
    for order, x in ((0, 0.0), (1, 0.0), (2, 1.0), (3, 1.0)):
        assert np.max(np.abs(modes.values(x, order))) < 1e-8 * modes.beta[-1] ** order
    # Integrals quoted in physics.md §3.1/§3.2
    np.testing.assert_allclose(g.bending_mean[:3], [0.78299, 0.43394, 0.25443], atol=2e-5)
    np.testing.assert_allclose(np.diag(g.bending_gravity)[:3], [1.5709, 8.6471, 24.952], rtol=1e-4)


def test_mode_derivatives_are_consistent():
    x = np.linspace(0.05, 0.95, 9)
    h = 1e-6
    for modes in (BendingModes.first(4), TorsionModes.spring(4, 0.3), TorsionModes.clamped(4),
                  TorsionModes.free_root(4)):
        for order in (0, 1):
            numeric = (modes.values(x + h, order) - modes.values(x - h, order)) / (2 * h)
            scale = np.max(np.abs(modes.values(x, order + 1)))
            assert np.max(np.abs(numeric - modes.values(x, order + 1))) < 1e-6 * scale


def test_geometric_coupling_integral_by_adaptive_quadrature():
    """K_ijk = ∫Θ_iψ_j''ψ_k'' from Gauss-Legendre equals scipy's adaptive quad."""
    bend, tors = BendingModes.first(3), TorsionModes.spring(3, 0.14664)
    k = galerkin_integrals(bend, tors).geometric
    for i, j, l in [(0, 0, 0), (0, 1, 2), (2, 1, 0), (1, 2, 2)]:
        ref = quad(lambda x: (tors.values(x)[0, i] * bend.values(x, 2)[0, j]
                              * bend.values(x, 2)[0, l]), 0, 1, limit=200)[0]
        assert k[i, j, l] == pytest.approx(ref, rel=1e-9, abs=1e-10)


def _closed_form_bending(ei: float, m: float, span: float, j: int) -> float:
    return _hz(BLEVINS_BETA[j] ** 2 * math.sqrt(ei / (m * span**4)))


def test_model_ii_frequencies(model_ii):
    """Flap 10.0 / 62.7 Hz, lag 23.5 Hz, spring torsion 19.19 Hz, each within 0.1 %."""
    model = model_ii.with_overrides({"environment.gravity": False})
    f = StructuralModel(model).natural_frequencies()
    bl = model.blade
    for j, paper in ((0, 10.0), (1, 62.7)):
        closed = _closed_form_bending(bl.flap_bending_stiffness, bl.mass_per_length, bl.span, j)
        assert f.flap[j] == pytest.approx(closed, rel=1e-3)
        assert f.flap[j] == pytest.approx(paper, rel=1e-3)
    lag = _closed_form_bending(bl.lag_bending_stiffness, bl.mass_per_length, bl.span, 0)
    assert f.lag[0] == pytest.approx(lag, rel=1e-3)
    assert f.lag[0] == pytest.approx(23.5, rel=1e-3)
    # κR tan κR = K_φR/GJ, solved here independently of the model's own root finder
    ratio = model.root.pitch_stiffness * bl.span / bl.torsional_stiffness
    kappa = brentq(lambda k: k * math.tan(k) - ratio, 1e-9, math.pi / 2 - 1e-9)
    torsion = _hz(kappa / bl.span * math.sqrt(bl.torsional_stiffness
                                               / (bl.mass_per_length * bl.mass_radius_of_gyration**2)))
    assert torsion == pytest.approx(19.19, abs=0.005)
    assert f.torsion[0] == pytest.approx(torsion, rel=1e-3)


def test_model_i_frequencies(model_i):
    """Flap 7.32 Hz and clamped torsion 82.4 Hz, within 0.1 % of closed form."""
    model = model_i.with_overrides({"environment.gravity": False})
    f = StructuralModel(model).natural_frequencies()
    bl = model.blade
    flap = _closed_form_bending(bl.flap_bending_stiffness, bl.mass_per_length, bl.span, 0)
    assert f.flap[0] == pytest.approx(flap, rel=1e-3)
    assert f.flap[0] == pytest.approx(7.32, rel=1e-3)
    torsion = _hz(math.pi / (2 * bl.span) * math.sqrt(
        bl.torsional_stiffness / (bl.mass_per_length * bl.mass_radius_of_gyration**2)))
    assert f.torsion[0] == pytest.approx(torsion, rel=1e-3)
    assert f.torsion[0] == pytest.approx(82.4, rel=1e-3)


def test_free_root_ritz_basis_converges_to_the_spring_mode(model_ii):
    """The free-root basis is a Ritz basis: an upper bound that converges to 19.19 Hz."""
    exact = StructuralModel(model_ii).natural_frequencies().torsion[0]
    previous = math.inf
    for n in (1, 2, 4, 8):
        model = model_ii.with_overrides({"discretisation.torsion_basis": "free_root",
                                         "discretisation.modes": n})
        f = StructuralModel(model).natural_frequencies().torsion[0]
        assert exact <= f < previous
        previous = f
    assert f == pytest.approx(exact, rel=2e-3)
    # N = 1 is the rigid blade on the spring, √(K/(mK_m²R)) = 19.65 Hz (physics.md §2.3)
    bl = model_ii.blade
    rigid = _hz(math.sqrt(model_ii.root.pitch_stiffness
                          / (bl.mass_per_length * bl.mass_radius_of_gyration**2 * bl.span)))
    one = StructuralModel(model_ii.with_overrides({"discretisation.torsion_basis": "free_root",
                                                   "discretisation.modes": 1}))
    assert one.natural_frequencies().torsion[0] == pytest.approx(rigid, rel=1e-9)


def test_gravity_softens_bending_by_the_rayleigh_estimate(model_ii):
    """Compressive self-weight: ω² drops by (g/R)∫(1−x̄)ψ'² (physics.md: D₁₁ = 30.8 s⁻²)."""
    on = StructuralModel(model_ii).natural_frequencies()
    off = StructuralModel(model_ii.with_overrides({"environment.gravity": False})).natural_frequencies()
    d11 = 9.80665 / model_ii.blade.span * 1.57088
    assert d11 == pytest.approx(30.8, abs=0.05)
    expected = math.sqrt((2 * math.pi * off.flap[0]) ** 2 - d11) / (2 * math.pi)
    assert on.flap[0] == pytest.approx(expected, rel=1e-4)
    assert on.torsion[0] == pytest.approx(off.torsion[0], rel=1e-12)


def test_coupled_frequencies_respect_the_inertial_coupling(model_ii):
    """With the CG behind the EA, flap and torsion repel: the coupled pair brackets them."""
    f = StructuralModel(model_ii.with_overrides({"environment.gravity": False})).natural_frequencies()
    assert f.coupled[0] < f.flap[0] and f.coupled[1] > f.torsion[0]
    decoupled = StructuralModel(model_ii.with_overrides(
        {"environment.gravity": False, "blade.mass_centroid_offset": 0.0})).natural_frequencies()
    np.testing.assert_allclose(np.sort(decoupled.coupled),
                               np.sort(np.concatenate([f.lag, f.flap, f.torsion])), rtol=1e-9)
