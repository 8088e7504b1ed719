"""The ensemble kernel (vectorised across trajectories) is the same model as the
single-trajectory kernel and the readable reference: the same right-hand side to round-off and
the same runs, events and divergences as :func:`blade_sim.simulate`."""

from __future__ import annotations

import math

import numpy as np
import pytest

from blade_excitation.waveforms import Sine
from blade_sim import (BladeSystem, Excitation, OperatingPoint, SimulationError, load_blade,
                       simulate, simulate_ensemble)
from blade_sim import kernel, kernel_ensemble

CONFIGS = {
    "stall freeplay": ("model_II", {"root.freeplay_half_width": 0.026}, {}),
    "attached, type 0, preload": ("model_II", {"root.freeplay_half_width": 0.02,
                                              "root.preload_moment": 0.05},
                                  {"stall": False, "geometric_nonlinearity": False}),
    "paper inflow and e": ("model_II", {"onera.inflow_angle": "paper",
                                        "onera.stall_e_form": "paper"}, {}),
    "exact inflow, N=3, 6 gauss strips, damped": ("model_II", {
        "onera.inflow_angle": "exact", "discretisation.strip_rule": "gauss",
        "discretisation.modes": 3, "discretisation.strips": 6,
        "blade.structural_damping_ratio": 0.02}, {}),
    "model_I clamped": ("model_I", {}, {}),
    "aero off": ("model_II", {}, {"aerodynamics": False}),
}


@pytest.mark.parametrize("name", list(CONFIGS))
def test_batched_rhs_matches_the_single_trajectory_kernel_on_random_states(name, rng):
    blade, overrides, op = CONFIGS[name]
    system = BladeSystem(load_blade(blade, overrides),
                         OperatingPoint(airspeed=20.0, setting_angle=math.radians(9), **op))
    km = kernel.pack(system)
    width = 11
    n3 = 3 * system.structure.n
    y = rng.normal(size=(system.layout.size, width))
    y[:n3] *= 0.05
    y[n3:2 * n3] *= 0.5
    y[2 * n3:] *= 0.3
    speeds = rng.uniform(8.0, 30.0, size=width)
    ydot = np.empty_like(y)
    mass = np.empty((n3, n3, width))
    j_alpha = np.empty((system.layout.strips, n3, width))
    rows = kernel_ensemble.new_rows(km, width)
    kernel_ensemble.rhs_batch(km, speeds, y, 0.01, 0.02, -0.3, ydot, mass, j_alpha, rows)
    for b in range(width):
        single = kernel.rhs(km, speeds[b], np.ascontiguousarray(y[:, b]), 0.01, 0.02, -0.3)
        np.testing.assert_allclose(ydot[:, b], single, rtol=1e-10,
                                   atol=1e-11 * np.max(np.abs(single)))


def test_ensemble_reproduces_single_runs_with_events_excitation_and_divergence():
    """Freeplay LCOs, a stable pluck and a divergence at 30 m/s, under a cam sine and a table
    sine: each member is the simulate() run for its airspeed and initial state."""
    model = load_blade("model_II", {"root.freeplay_half_width": math.radians(1.5)})
    excitation = Excitation(pitch=Sine(math.radians(0.3), 4.3, ramp=0.05),
                            lateral=Sine(0.0005, 7.0, ramp=0.05))
    speeds = np.array([10.0, 12.0, 15.0, 30.0, 11.0])
    plucks = np.radians([2.0, 2.0, 1.0, 2.0, 0.5])
    shared = BladeSystem(model, OperatingPoint(airspeed=12.0, setting_angle=math.radians(5)),
                         excitation)
    states = np.array([shared.pluck_state(p) for p in plucks])
    ensemble = simulate_ensemble(shared, 1.0, airspeeds=speeds, initial_states=states)
    assert ensemble.status.count("diverged") == 1
    for m, speed in enumerate(speeds):
        system = BladeSystem(model, OperatingPoint(airspeed=speed, setting_angle=math.radians(5)),
                             excitation)
        single = simulate(system, 1.0, initial_state=states[m])
        assert ensemble.status[m] == single.status
        assert ensemble.freeplay_crossings[m] == single.freeplay_crossings
        valid = ensemble.valid_samples[m]
        assert valid == single.time.size
        np.testing.assert_allclose(ensemble.outputs[m, :valid], single.outputs, rtol=0,
                                   atol=1e-9 * np.max(np.abs(single.outputs)))
        assert np.all(np.isnan(ensemble.outputs[m, valid:]))
        if single.diverged:
            assert ensemble.divergence_times[m] == pytest.approx(single.divergence_time)
            np.testing.assert_allclose(ensemble.final_states[m], single.final_state, rtol=0,
                                       atol=1e-9 * np.max(np.abs(single.final_state)))
        else:
            assert math.isnan(ensemble.divergence_times[m])


def test_bad_ensemble_input_is_refused_with_the_reason():
    system = BladeSystem(load_blade("model_II"), OperatingPoint(airspeed=12.0))
    with pytest.raises(SimulationError, match="airspeeds"):
        simulate_ensemble(system, 0.1, airspeeds=[12.0, float("nan")])
    with pytest.raises(SimulationError, match="aerodynamics off"):
        simulate_ensemble(system, 0.1, airspeeds=[0.0, 12.0])
    with pytest.raises(SimulationError, match="shape"):
        simulate_ensemble(system, 0.1, airspeeds=[10.0, 12.0],
                          initial_states=np.zeros((3, system.layout.size)))
    with pytest.raises(SimulationError, match="duration"):
        simulate_ensemble(system, -1.0, airspeeds=[12.0])


@pytest.mark.parametrize("trajectories, threads, width", [(64, 2, 32), (64, 1, 64), (5, 2, 3),
                                                          (1000, 2, 64), (1, 2, 1)])
def test_batches_give_every_thread_work(trajectories, threads, width):
    assert kernel_ensemble.batch_width(trajectories, threads) == width


def test_ensembles_from_several_threads_take_turns():
    """numba's workqueue layer aborts on concurrent parallel launches; the ensemble serialises
    them, so threads (e.g. of a multi-threaded executor) can each run one."""
    import threading

    system = BladeSystem(load_blade("model_II"), OperatingPoint(airspeed=12.0))
    speeds = np.linspace(9.0, 16.0, 8)
    results: list[list[str]] = []
    threads = [threading.Thread(target=lambda: results.append(
        simulate_ensemble(system, 0.2, airspeeds=speeds).status)) for _ in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert results == [["completed"] * 8] * 3
