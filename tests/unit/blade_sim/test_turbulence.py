"""Tunnel turbulence (blade_sim.turbulence): the Dryden spectra and variances, determinism on
the sample grid, and the rig's use of it."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.integrate
import scipy.signal

from blade_sim.errors import SimulationError
from blade_sim.params import load_blade
from blade_sim.rig import Rig, RigConfig
from blade_sim.turbulence import GustGenerator, Turbulence, dryden_psd

pytestmark = pytest.mark.xdist_group("ros2cli")   # CPU-bound: not beside the timing tests

FS = 1000.0


def _gusts(turbulence: Turbulence, speed: float, samples: int, cuts=(50_000,)) -> np.ndarray:
    generator = GustGenerator(turbulence, FS)
    rows, done, k = [], 0, 0
    while done < samples:
        n = min(cuts[k % len(cuts)], samples - done)
        rows.append(generator.extend(np.full(n, speed)))
        done += n
        k += 1
    return turbulence.intensity * speed * np.vstack(rows)


def test_dryden_psd_integrates_to_the_intensity():
    """The PSD formulas carry σ² = (intensity · U)² (an independent check of their
    normalisation: ∫₀^∞ Φ df, by quadrature)."""
    for component in ("u", "w"):
        var, _err = scipy.integrate.quad(
            lambda f: dryden_psd(component, f, 18.0, 0.02, 0.3), 0, np.inf, limit=200)
        assert var == pytest.approx((0.02 * 18.0) ** 2, rel=1e-6)


@pytest.mark.parametrize("speed,length", [(12.0, 0.2), (24.0, 0.5)])
def test_generated_gusts_have_the_dryden_variance_and_spectrum(speed, length):
    turbulence = Turbulence(0.01, length, seed=4)
    g = _gusts(turbulence, speed, 400_000)
    sigma = 0.01 * speed
    for column, component in ((0, "u"), (1, "w")):
        x = g[:, column]
        assert np.std(x) == pytest.approx(sigma, rel=0.04)
        f, p = scipy.signal.welch(x, FS, nperseg=4096)
        band = (f > 1.0) & (f < 60.0)
        ratio = p[band] / dryden_psd(component, f[band], speed, 0.01, length)
        # 97 Welch segments: each bin scatters by ~10 %; averaged over octaves it is ~2 %
        for lo in (1.0, 2.0, 4.0, 8.0, 16.0, 32.0):
            octave = (f[band] >= lo) & (f[band] < 2 * lo)
            assert np.mean(ratio[octave]) == pytest.approx(1.0, abs=0.08), (component, lo)


def test_gusts_do_not_depend_on_how_the_run_is_cut():
    turbulence = Turbulence(0.02, 0.2, seed=9)
    whole = _gusts(turbulence, 20.0, 5000, cuts=(5000,))
    cut = _gusts(turbulence, 20.0, 5000, cuts=(7, 1, 1023, 1025, 300))
    assert np.array_equal(whole, cut)
    other = _gusts(Turbulence(0.02, 0.2, seed=10), 20.0, 5000)
    assert not np.allclose(whole, other)


@pytest.mark.parametrize("kwargs", [{"intensity": -0.01}, {"intensity": 0.5},
                                    {"length_scale": 0.0}, {"intensity": float("nan")},
                                    {"seed": -1}, {"seed": 1.5}])
def test_bad_turbulence_settings_are_refused(kwargs):
    with pytest.raises(SimulationError):
        Turbulence(**kwargs)


def _rig(turbulence: Turbulence, airspeed: float = 18.0) -> Rig:
    return Rig(RigConfig(load_blade("model_II"), airspeed=airspeed, stall=False,
                         turbulence=turbulence))


def test_the_rig_with_turbulence_is_the_same_however_it_is_advanced():
    turbulence = Turbulence(0.01, 0.2, seed=2)
    one = _rig(turbulence).advance(3000).values
    rig = _rig(turbulence)
    parts = np.vstack([rig.advance(n).values for n in (1, 999, 1024, 976)])
    assert np.array_equal(one, parts)


def test_turbulence_buffets_the_blade_and_leaves_the_airspeed_channel_at_the_mean():
    quiet = _rig(Turbulence())
    still = quiet.advance(2000).values
    rig = _rig(Turbulence(0.01, 0.2, seed=2))
    values = rig.advance(2000).values
    twist = rig.channels.index("tip_twist")
    airspeed = rig.channels.index("airspeed")
    assert np.max(np.abs(still[:, twist])) < 1e-12          # no disturbance, no motion
    assert np.std(values[1000:, twist]) > 1e-3              # ~0.1° of buffeting at 1 %
    assert np.all(values[:, airspeed] == 18.0)


def test_turbulence_survives_a_trip_deterministically():
    """A trip stops a chunk short: the gusts are regenerated from the last sample, so the run
    does not depend on where the chunks were cut."""
    config = RigConfig(load_blade("model_II"), airspeed=27.0, stall=False,
                       turbulence=Turbulence(0.01, 0.2, seed=3))
    rig = Rig(config)
    whole = rig.advance(6000).values
    assert rig.trips == 1
    rig = Rig(config)
    parts = np.vstack([rig.advance(n).values for n in (2500, 1, 1499, 2000)])
    assert np.array_equal(whole, parts)
