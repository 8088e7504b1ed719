"""Regenerate docs/validation.md, docs/validation.json and docs/figures/*.png.

Every number in the report is computed here from the shipped blade files and the core; nothing
is copied in except the paper's own values (Tang & Dowell 1993, physics.md §8).

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python docs/make_validation.py
(about three minutes on two cores).
"""

from __future__ import annotations

import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np
from scipy.signal import find_peaks, welch

from blade_excitation.waveforms import Sine
from blade_sim import BladeSystem, Excitation, OperatingPoint, load_blade, simulate
from blade_sim.describing import freeplay_lco
from blade_tunnel.plots import (plot_forced, plot_lco_amplitude, plot_lco_branches, plot_psd,
                             plot_root_locus, plot_statics, plot_vg_vf)
from blade_sim.polar_fit import inline_polar
from blade_sim.stability import flutter_search
from blade_sim.statics import ConvergenceError, solve_static
from blade_tunnel.sweeps import forced_response, lco_sweep, onset_and_divergence

DOCS = Path(__file__).resolve().parent
FIG = DOCS / "figures"
#: The model II blade file the report is for (``--blade``; default the shipped model_II).
BLADE = "model_II"
DEG = math.pi / 180.0
PAPER_PHI_A = 1.5 * DEG


def pct(ours: float | None, ref: float | None) -> str:
    if ours is None or ref is None:
        return "—"
    return f"{(ours - ref) / ref * 100:+.1f} %"


def fmt(x: float | None, digits: int = 2, unit: str = "") -> str:
    return "none" if x is None else f"{x:.{digits}f}{unit}"


def flutter_section(out: dict, lines: list[str]) -> None:
    m2 = load_blade(BLADE)
    speeds = np.arange(5.0, 40.01, 0.5)
    base = flutter_search(m2, speeds)
    plot_vg_vf(base, FIG / "model_II_vg_vf.png", "model II, N = 2, NN = 4, θ₀ = 0")
    plot_root_locus(base, FIG / "model_II_root_locus.png", "model II root locus, 5-40 m/s")
    conv = {}
    for label, ov in (("N = 2, NN = 4 (paper)", {}), ("N = 3, NN = 4", {"discretisation.modes": 3}),
                      ("N = 2, NN = 8", {"discretisation.strips": 8}),
                      ("N = 2, NN = 20", {"discretisation.strips": 20}),
                      ("N = 3, NN = 20", {"discretisation.modes": 3, "discretisation.strips": 20}),
                      ("N = 2, NN = 8 Gauss", {"discretisation.strips": 8,
                                               "discretisation.strip_rule": "gauss"}),
                      ("N = 4, NN = 8", {"discretisation.modes": 4, "discretisation.strips": 8})):
        r = flutter_search(m2.with_overrides(ov), np.arange(15.0, 35.01, 1.0))
        conv[label] = (r.flutter_speed, r.flutter_frequency)
    out["flutter"] = {"speed": base.flutter_speed, "frequency": base.flutter_frequency,
                      "convergence": conv}
    m1 = load_blade("model_I")
    r1 = flutter_search(m1, np.arange(20.0, 200.01, 2.0))
    gj39 = m1.blade.torsional_stiffness * (39.0 / 82.36) ** 2
    r1b = flutter_search(m1.with_overrides({"blade.torsional_stiffness": gj39}),
                         np.arange(20.0, 120.01, 1.0))
    out["model_I_flutter"] = {"speed": r1.flutter_speed, "frequency": r1.flutter_frequency,
                              "torsion_39Hz_speed": r1b.flutter_speed,
                              "torsion_39Hz_frequency": r1b.flutter_frequency}
    # flutter-frequency sensitivity to the structural inputs (±10 %)
    sens = []
    b = m2.blade
    for name, key, value in (
            ("mass per length m", "blade.mass_per_length", b.mass_per_length),
            ("radius of gyration K_m", "blade.mass_radius_of_gyration", b.mass_radius_of_gyration),
            ("root spring K_φs", "root.pitch_stiffness", m2.root.pitch_stiffness),
            ("flap stiffness EI₁", "blade.flap_bending_stiffness", b.flap_bending_stiffness),
            ("torsional stiffness GJ", "blade.torsional_stiffness", b.torsional_stiffness),
            ("CG offset e", "blade.mass_centroid_offset", b.mass_centroid_offset),
            ("a.c. offset d_ac", "blade.aerodynamic_centre_offset", b.aerodynamic_centre_offset),
            ("air density ρ", "environment.air_density", m2.environment.air_density),
            ("lift slope a₀", "airfoil.lift_curve_slope", m2.airfoil.lift_curve_slope)):
        row = [name]
        for factor in (0.9, 1.1):
            r = flutter_search(m2.with_overrides({key: value * factor}), np.arange(10.0, 45.01, 1.0))
            row.append((r.flutter_speed, r.flutter_frequency))
        sens.append(row)
    for name, ov in (("ONERA reference axis = c/4 (U5)", {"onera.reference_axis": "quarter_chord"}),
                     ("λ = 0.15, α_L = 0.55 (Theodorsen fit)", {"onera.lambda_lift": 0.15,
                                                               "onera.alpha_lift": 0.55}),
                     ("inflow angle: paper form (U12)", {"onera.inflow_angle": "paper"}),
                     ("ρ = 1.225 (U11)", {"environment.air_density": 1.225}),
                     ("a₀ = 2π (U1)", {"airfoil.lift_curve_slope": 2 * math.pi}),
                     ("gravity off", {"environment.gravity": False}),
                     ("free-root torsion basis (U9)", {"discretisation.torsion_basis": "free_root"}),
                     ("all stiffnesses ×1.1 (hammer test, U13)", {
                         "blade.flap_bending_stiffness": b.flap_bending_stiffness * 1.1,
                         "blade.lag_bending_stiffness": b.lag_bending_stiffness * 1.1,
                         "blade.torsional_stiffness": b.torsional_stiffness * 1.1,
                         "root.pitch_stiffness": m2.root.pitch_stiffness * 1.1})):
        r = flutter_search(m2.with_overrides(ov), np.arange(10.0, 45.01, 1.0))
        sens.append([name, (r.flutter_speed, r.flutter_frequency), None])
    out["flutter_sensitivity"] = sens

    U, f = base.flutter_speed, base.flutter_frequency
    lines += [
        "## 1. Linear flutter (Case A, Eq. 16)",
        "",
        "Attached-flow ONERA, linearised about the static equilibrium, modes tracked by shape "
        "(MAC) across airspeed, crossing located by Brent's method (xtol 1e-4 m/s).",
        "",
        "| case | paper theory | paper test | this project | difference to theory |",
        "|---|---|---|---|---|",
        f"| model II U_cr, N = 2, NN = 4 | 25.7 m/s | 28.51 m/s | {U:.2f} m/s | {pct(U, 25.7)} |",
        f"| model II f_cr | 15.8 Hz | 16.25 Hz | {f:.2f} Hz | {pct(f, 15.8)} |",
        f"| model II U_cr, N = 3 | 26.1 m/s | — | {conv['N = 3, NN = 4'][0]:.2f} m/s | "
        f"{pct(conv['N = 3, NN = 4'][0], 26.1)} |",
        f"| model I U_cr (clamped) | 65.5 m/s | — | {fmt(r1.flutter_speed, 1, ' m/s')} "
        f"({fmt(r1.flutter_frequency, 1, ' Hz')}) | {pct(r1.flutter_speed, 65.5)} |",
        f"| model I, GJ scaled to 39 Hz torsion (U6) | 65.5 m/s | — | "
        f"{fmt(r1b.flutter_speed, 1, ' m/s')} ({fmt(r1b.flutter_frequency, 1, ' Hz')}) | "
        f"{pct(r1b.flutter_speed, 65.5)} |",
        "",
        "![V-g and V-f](figures/model_II_vg_vf.png) ![root locus](figures/model_II_root_locus.png)",
        "",
        "Convergence in modes and strips:",
        "",
        "| discretisation | U_cr [m/s] | f_cr [Hz] |",
        "|---|---|---|",
        *[f"| {k} | {v[0]:.3f} | {v[1]:.3f} |" for k, v in conv.items()],
        "",
        "The N = 2 and N = 3 values differ by less than 0.1 %, as the paper found (25.7 against "
        "26.1 m/s). Model I as printed in Table 1 (GJ = 2500 lb in², clamped torsion 82 Hz) does "
        "not flutter near 65.5 m/s; with the torsion frequency set to the tabulated 39 Hz it does "
        "(physics.md U6: Table 1 is probably garbled for model I; model I serves the statics only).",
        "",
        f"**Flutter frequency.** f_cr = {f:.2f} Hz is {abs((f - 15.8) / 15.8) * 100:.0f} % below the "
        "paper's 15.8 Hz. f_cr is where the flap and first-torsion branches coalesce (V-f plot), so "
        "it is set by the structural inertia and stiffness, not by the aerodynamic uncertainties. "
        "The sensitivity table shows this: the ONERA reference axis, λ/α_L, the inflow form, ρ, a₀ "
        "and gravity each move f_cr by less than 0.2 Hz, while a 10 % change of the mass per length, "
        "K_m, K_φs or EI₁ moves it by 0.25-0.75 Hz. The Table 1 mass unit is itself a typo "
        "(physics.md §2.1), and the hammer-test frequencies were 3-5 % above the analytic ones.",
        "",
        "| input (±10 %) | U_cr, f_cr at ×0.9 | U_cr, f_cr at ×1.1 |",
        "|---|---|---|",
    ]
    for row in sens:
        a = row[1]
        b_ = row[2]
        cell_a = f"{a[0]:.2f} m/s, {a[1]:.2f} Hz" if a[0] else "none"
        cell_b = "" if b_ is None else (f"{b_[0]:.2f} m/s, {b_[1]:.2f} Hz" if b_[0] else "none")
        lines.append(f"| {row[0]} | {cell_a} | {cell_b} |")
    lines.append("")


def statics_section(out: dict, lines: list[str]) -> None:
    m1 = load_blade("model_I")
    thetas = np.arange(0.0, 20.01, 1.0)
    curves = {}
    table = {}
    for U in (18.03, 25.5):
        for stall, aero in ((False, "linear aero"), (True, "nonlinear aero")):
            twist = []
            guess = None
            for th in thetas:
                system = BladeSystem(m1, OperatingPoint(airspeed=U, setting_angle=th * DEG,
                                                        stall=stall))
                try:
                    eq = solve_static(system, guess)
                    guess = eq.state[:9]
                    twist.append(math.degrees(eq.tip_elastic_twist))
                except ConvergenceError:
                    guess = None
                    twist.append(float("nan"))
            curves[f"U = {U} m/s, {aero}"] = twist
            table[(U, aero)] = twist
    plot_statics(thetas, curves, FIG / "model_I_statics.png", "model I, elastic tip twist (Fig. 2)")
    out["model_I_statics"] = {k: v for k, v in curves.items()}
    i10, i20 = 10, 20
    lines += [
        "## 2. Static deflections, model I (Fig. 2)",
        "",
        "Newton-Raphson on the 3N static equations (N = 3 as in the paper), linear static "
        "aerodynamics (Eq. 15) against the nonlinear static polar.",
        "",
        "| U | θ₀ | φ_te linear aero | φ_te nonlinear aero |",
        "|---|---|---|---|",
        *[f"| {U} m/s | {thetas[i]:.0f}° | {table[(U, 'linear aero')][i]:.4f}° | "
          f"{table[(U, 'nonlinear aero')][i]:.4f}° |" for U in (18.03, 25.5) for i in (i10, i20)],
        "",
        "![statics](figures/model_I_statics.png)",
        "",
        "As in the paper, both models agree below α_st = 13° and separate above it, and the "
        "difference grows with dynamic pressure. The paper's measured twists are not in the "
        "text (only in its Fig. 2), so no number-by-number comparison is possible here. The "
        "twist itself is small (hundredths of a degree per degree of θ₀): model I's torsion is "
        "stiff and the a.c. is only 0.05 c ahead of the EA.",
        "",
    ]


def lco_section(out: dict, lines: list[str]) -> None:
    m2 = load_blade(BLADE)
    speeds = np.arange(12.0, 30.01, 0.25)
    paper = {1: {1: (None, 25.1), 0: (None, 25.35)}, 5: {1: (22.5, 23.2), 0: (23.0, 23.7)},
             10: {1: (14.0, 16.25), 0: (14.2, 17.3)}}
    rows = []
    sweeps_for_plot = {}
    res = {}
    for th in (1, 5, 10):
        for typ in (1, 0):
            pts = lco_sweep(m2, speeds, setting_angle=th * DEG, geometric_nonlinearity=typ == 1,
                            duration=6.0, settle=4.0)
            onset, div = onset_and_divergence(pts)
            res[(th, typ)] = (onset, div)
            sweeps_for_plot[f"θ₀={th}° type {typ}"] = pts
            p_on, p_div = paper[th][typ]
            rows.append(f"| {th}° | {typ} | {fmt(p_on, 2)} | {fmt(onset, 2)} | {pct(onset, p_on)} | "
                        f"{fmt(p_div, 2)} | {fmt(div, 2)} | {pct(div, p_div)} |")
    plot_lco_amplitude(sweeps_for_plot, FIG / "model_II_stall_lco.png",
                       "model II tip-twist bounds, stall on, φ_r(0) = 1°")
    out["stall_lco"] = {f"theta0={k[0]} type={k[1]}": v for k, v in res.items()}
    # sensitivity to the stall coefficients, θ₀ = 5°, type 1
    sens_rows = []
    variants = {
        "default (Petot form, e = −0.6ΔC², Δ_l = 0.40, α_w = 2°)": {},
        "paper's literal e form (U2)": {"onera.stall_e_form": "paper"},
        "e = −0.07ΔC² (U2)": {"onera.stall_e": [0.0, -0.07]},
        "lift drop Δ_l = 0.6 (U1)": {"airfoil.static_polar": inline_polar(lift_drop=0.6)},
        "lift drop Δ_l = 0.2 (U1)": {"airfoil.static_polar": inline_polar(lift_drop=0.2)},
        "stall width α_w = 4° (U1)": {"airfoil.static_polar": inline_polar(stall_width_deg=4.0)},
        "structural damping ζ = 1 % (U11)": {"blade.structural_damping_ratio": 0.01},
    }
    sens = {}
    for name, ov in variants.items():
        pts = lco_sweep(m2.with_overrides(ov), speeds, setting_angle=5 * DEG, duration=6.0,
                        settle=4.0)
        onset, div = onset_and_divergence(pts)
        at = next((p for p in pts if abs(p.airspeed - 23.5) < 1e-9), None)
        lcu = None if at is None or at.status == "diverged" else math.degrees(at.upper)
        sens[name] = (onset, div, lcu)
        sens_rows.append(f"| {name} | {fmt(onset, 2)} | {fmt(div, 2)} | "
                         f"{'diverged' if lcu is None else f'{lcu:.3f}°'} |")
    out["stall_sensitivity"] = sens
    # θ₀ = 10°: the static angle of attack stays below α_st = 13°; a lower stall angle (U1)
    eq10 = solve_static(BladeSystem(m2, OperatingPoint(airspeed=14.0, setting_angle=10 * DEG)))
    alpha14 = float(np.degrees(np.max(eq10.angle_of_attack)))
    stall_rows = []
    stall_res = {}
    for ast in (13.0, 12.0, 11.0):
        ov = {"airfoil.static_polar": inline_polar(stall_angle_deg=ast),
              "airfoil.stall_angle": ast * DEG}
        for typ in (1, 0):
            pts = lco_sweep(m2.with_overrides(ov), np.arange(12.0, 30.01, 0.5),
                            setting_angle=10 * DEG, geometric_nonlinearity=typ == 1,
                            duration=6.0, settle=4.0)
            onset, div = onset_and_divergence(pts)
            stall_res[(ast, typ)] = (onset, div)
            p_on, p_div = paper[10][typ]
            stall_rows.append(f"| {ast:.0f}° | {typ} | {fmt(onset, 1)} ({fmt(p_on, 1)}) | "
                              f"{fmt(div, 1)} ({fmt(p_div, 2)}) |")
    out["theta10_stall_angle"] = {f"{k[0]} type {k[1]}": v for k, v in stall_res.items()}
    lines += [
        "## 3. Stall limit cycles and divergence, model II (Fig. 3)",
        "",
        "Time integration of Eq. (20) without excitation, from the static equilibrium disturbed "
        "by φ_r(0) = 1°, 6 s per point, 0.25 m/s steps, the last 2 s classified. 'Onset' is the "
        "first speed with a sustained oscillation; 'divergence' the first speed at which the tip "
        "twist exceeds the rig's 40° limit. (With zero structural damping the lag modes have "
        "almost no aerodynamic damping and ring on faintly; such residues under 10 % of the "
        "disturbance count as decayed.) The paper gives no separate onset for θ₀ = 1°: both types "
        "'tend to a limit cycle' above U_cr = 25.7 m/s and diverge at 25.1 / 25.35 m/s.",
        "",
        "| θ₀ | type | paper onset | ours | diff. | paper divergence | ours | diff. |",
        "|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        "![stall LCO](figures/model_II_stall_lco.png)",
        "",
        f"θ₀ = 5° reproduces the paper's narrow type 1 band (onset {pct(res[(5, 1)][0], 22.5)}, "
        f"divergence {pct(res[(5, 1)][1], 23.2)}); type 0 goes unstable about "
        f"{pct(res[(5, 0)][1], 23.7)} later than the paper. In this model that band is bounded by "
        "the geometric (type 1) nonlinearity below stall: the peak angle of attack inside it stays "
        "under α_st, so the stall inputs do not change it at all (second table below), whereas the "
        "paper attributes its LCOs to stall. θ₀ = 10° does not reproduce the paper: at "
        f"14 m/s the static angle of attack is only {alpha14:.1f}°, below α_st = 13°, so the stall "
        "that the paper names as 'the dominant reason for the observed limit cycle' is not engaged "
        "until much higher speeds, and the instability follows the linear-flutter boundary "
        "instead. The paper's own static polars (its Eqs. 21-22, fitted to low-Reynolds-number "
        "data, Re ≈ 6×10⁴ at 14 m/s) are not in the text; a lower effective stall angle moves "
        "both θ₀ = 10° speeds toward the paper's (table below). The default keeps the paper's "
        "stated α_st = 13°. [stall_study.md](stall_study.md) tries the other inputs the issue "
        "names (the polar at low Reynolds number, the ONERA stall coefficients, the inflow "
        "angle, damping); the blade file `model_II_low_re_stall` is the variant it points to, "
        "with its stall angle and width fitted by `blade-tunnel calibrate` "
        "([calibrations/model_II_theta10_stall](calibrations/model_II_theta10_stall/report.md)) "
        "(§9 and [variants/model_II_low_re_stall.md](variants/model_II_low_re_stall.md)).",
        "",
        "θ₀ = 10°, effect of the stall angle α_st (paper values in brackets):",
        "",
        "| α_st | type | onset [m/s] | divergence [m/s] |",
        "|---|---|---|---|",
        *stall_rows,
        "",
        "Sensitivity of θ₀ = 5°, type 1 to the uncertain stall inputs (U1, U2) and to damping. "
        "The stall inputs leave onset, divergence and the LCO amplitude unchanged to the last digit "
        "(the blade does not stall before it diverges); structural damping moves them:",
        "",
        "| variant | onset [m/s] | divergence [m/s] | LC_u of tip twist at 23.5 m/s |",
        "|---|---|---|---|",
        *sens_rows,
        "",
    ]


#: The readings of the paper's φ_a = 1.5° (physics.md U8) as blade-file overrides: the dead band
#: [−1.5°, 1.5°] (half-width, the default), [−0.75°, 0.75°] (full width), and [0°, 1.5°] (the full
#: width measured from the unloaded root: a one-sided gap, the wire spring's support touching one
#: side of its slot at zero pitch).
FREEPLAY_READINGS = {
    "half-width 1.5° (default reading)": {"root.freeplay_half_width": PAPER_PHI_A},
    "full width 1.5° (U8 alternative)": {"root.freeplay_half_width": 0.5 * PAPER_PHI_A},
    "one-sided gap 0 to 1.5°": {"root.freeplay_half_width": 0.5 * PAPER_PHI_A,
                                "root.freeplay_centre": 0.5 * PAPER_PHI_A},
}
#: The pluck amplitude of the large freeplay LCO: above it a settled motion is the large limit
#: cycle about the band, below it the small oscillation about a rest point beside a band edge.
LARGE_LCO = 0.5 * DEG


def _chaos_search() -> dict:
    """docs/maps/chaos_search.json (docs/make_chaos_summary.py), or {} before it is made."""
    path = DOCS / "maps" / "chaos_search.json"
    return json.loads(path.read_text()) if path.exists() and BLADE == "model_II" else {}


#: The chaos-search maps' key of each freeplay reading (maps/chaos_search_type{1,0}_KEY.yaml).
SEARCH_KEYS = {"half-width 1.5° (default reading)": "half",
               "full width 1.5° (U8 alternative)": "full", "one-sided gap 0 to 1.5°": "gap"}


def freeplay_evidence(fp: dict, search: dict) -> list[tuple[str, list[tuple[str, str]]]]:
    """Per observation of Figs. 8, 12, 14 and 9-12, per reading: (value, pass/fail), with the
    tolerances of §9 (10 % for the rest position and the frequency)."""
    readings = list(FREEPLAY_READINGS)

    def within(x, refs):
        return x is not None and min(abs(x - r) / r for r in refs) <= 0.10

    rows = []
    cells = []
    for label in readings:
        t = fp["pluck_threshold_deg"][label]
        cells.append((f"threshold {fmt(t, 1, '°')}",
                      "pass" if t is not None and 1.0 < t <= 2.0 + 1e-9 else "fail"))
    rows.append(("Fig. 8, 10.5 m/s: φ_r(0) = 1° settles, 2° reaches the LCO", cells))
    rows.append(("Fig. 12: rest position φ_p+ = 1.6° (Eq. 17, 9.5 m/s)",
                 [(f"{fp['rest_position_deg'][label]:.2f}°",
                   "pass" if within(fp["rest_position_deg"][label], [1.6]) else "fail")
                  for label in readings]))
    cells = []
    for label in readings:
        peaks = fp["forced_peaks"][label]
        dominant = max(peaks, key=lambda p: p[1])[0] if peaks else None
        cells.append((f"{fmt(dominant, 2, ' Hz')}",
                      "pass" if within(dominant, [11.8, 11.25]) else "fail"))
    rows.append(("Fig. 14: dominant flap peak 11.8 Hz (test 11.25 Hz)", cells))
    cells = []
    for label in readings:
        key = SEARCH_KEYS[label]
        one, zero = search.get(f"type1_{key}"), search.get(f"type0_{key}")
        if one is None or zero is None:
            cells.append(("not searched", "—"))
            continue
        a1, a0 = one["aperiodic"], zero["aperiodic"]
        cells.append((f"type 1: {a1}, type 0: {a0}", "pass" if a1 > 0 and a1 >= a0 else "fail"))
    rows.append(("Figs. 9-12: aperiodic motion near U 9-11 m/s, φ_r(0) 1-3°, more in type 1",
                 cells))
    return rows


def freeplay_section(out: dict, lines: list[str]) -> None:
    models = {label: load_blade(BLADE, overrides) for label, overrides in FREEPLAY_READINGS.items()}
    m_half = models["half-width 1.5° (default reading)"]
    speeds = [8.0, 8.5, 9.0, 9.5, 10.0, 10.5, 11.0, 12.0, 13.0, 14.0, 16.0]
    lco = freeplay_lco(m_half, speeds, ratios=np.linspace(0.15, 1.0, 24),
                       search_speeds=np.arange(1.0, 40.1, 0.5))
    sim_pts = lco_sweep(m_half, [9.0, 10.5, 12.0, 14.0, 16.0], initial_root_pitch=3.5 * DEG,
                        duration=6.0, settle=4.0, channel="root_pitch")
    simulated = [(p.airspeed, p.amplitude / PAPER_PHI_A) for p in sim_pts if p.status == "lco"]
    plot_lco_branches(lco, FIG / "model_II_freeplay_mu.png", simulated=simulated,
                      title="freeplay φ_a = 1.5° (half-width), θ₀ = 0, type 1 (Fig. 8)")
    at = lco.airspeed == 10.5
    unstable_amp = float(lco.amplitude[at & ~lco.stable][0]) if np.any(at & ~lco.stable) else None
    stable_mu = float(lco.mu[at & lco.stable][0]) if np.any(at & lco.stable) else None
    lowest = float(lco.airspeed.min()) if lco.airspeed.size else None
    ic = {}
    thresholds = {}
    plucks = np.round(np.arange(1.0, 3.01, 0.1), 2)
    for label, model in models.items():
        pts = lco_sweep(model, [10.5], initial_root_pitch=[1.0 * DEG, 2.0 * DEG],
                        duration=6.0, settle=4.0, channel="root_pitch")
        ic[label] = [(math.degrees(p.initial_root_pitch), p.status, math.degrees(p.amplitude),
                      math.degrees(p.mean)) for p in pts]
        # the smallest pluck (0.1° steps) that reaches the large LCO at 10.5 m/s
        pts = lco_sweep(model, [10.5], initial_root_pitch=list(plucks * DEG), duration=8.0,
                        settle=4.0, channel="root_pitch")
        large = [math.degrees(p.initial_root_pitch) for p in pts if p.amplitude > LARGE_LCO]
        thresholds[label] = min(large) if large else None
    # the rest position φ_p+ of Fig. 12 (Eq. 17: the static solution beside the upper band edge),
    # θ₀ = 0, type 1, 9.5 m/s: solved on the upper branch (started from a twist above the band)
    rest = {}
    for label, model in models.items():
        system = BladeSystem(model, OperatingPoint(airspeed=9.5, setting_angle=0.0))
        n3 = 3 * system.structure.n
        upper_edge = system.structure.spring.band[1]
        eq = solve_static(system, initial=system.pluck_state(upper_edge + 0.5 * PAPER_PHI_A)[:n3])
        rest[label] = math.degrees(eq.root_pitch)
    # forced freeplay response, Fig. 14
    spectra = {}
    peaks = {}
    for label, model in models.items():
        system = BladeSystem(model, OperatingPoint(airspeed=9.0, setting_angle=5 * DEG),
                             Excitation(pitch=Sine(1.0 * DEG, 4.3, phase=math.pi / 2)))
        r = simulate(system, 20.0)
        x = r.channel("tip_flap")[2000:]
        freq, psd = welch(x - x.mean(), fs=1000.0, nperseg=4096)
        spectra[label] = psd
        idx, _ = find_peaks(psd, height=0.01 * psd.max())
        top = sorted(idx, key=lambda i: -psd[i])[:3]
        peaks[label] = [(float(freq[i]), float(psd[i] / psd.max())) for i in top]
        peaks[label + " crossings"] = r.freeplay_crossings
    plot_psd(freq, spectra, FIG / "model_II_freeplay_forced_psd.png",
             "flap PSD, θ_c = 1°, Ω = 4.3 Hz, θ₀ = 5°, U = 9 m/s, φ_a = 1.5° (Fig. 14)")
    # aperiodic / chaotic cases (Figs. 9-12)
    chaos = {}
    for typ in (1, 0):
        pts = lco_sweep(m_half, [9.5, 10.5], initial_root_pitch=2.0 * DEG, duration=8.0, settle=3.0,
                        channel="root_pitch", geometric_nonlinearity=typ == 1)
        chaos[typ] = [(p.airspeed, p.status, math.degrees(p.mean), math.degrees(p.amplitude),
                       p.peak_scatter) for p in pts]
    out["freeplay"] = {"lowest_lco_speed": lowest, "stable_mu_10.5": stable_mu,
                       "unstable_amplitude_10.5_deg": None if unstable_amp is None else math.degrees(unstable_amp),
                       "simulated_mu": simulated, "initial_condition": ic, "forced_peaks": peaks,
                       "pluck_threshold_deg": thresholds, "rest_position_deg": rest,
                       "chaos": {str(k): v for k, v in chaos.items()}}

    def ic_rows() -> list[str]:
        rows = []
        for label, entries in ic.items():
            for pluck, status, amp, mean in entries:
                rows.append(f"| {label} | {pluck:.1f}° | {status} | {amp:.3f}° | {mean:.3f}° |")
        return rows

    evidence = freeplay_evidence(out["freeplay"], _chaos_search())
    lines += [
        "## 4. Freeplay (Figs. 8-14)",
        "",
        "The paper's φ_a = 1.5° is read as the **half-width** of the dead band by default "
        "(physics.md §5, U8): the paper's Eq. 4 puts the band at φ_p ± φ_a and its Eq. 17 the "
        "rest positions φ_p± at ±φ_a beside it. Two alternatives are reported beside it: φ_a as "
        "the full dead space (band ±0.75°), and the full dead space measured from the unloaded "
        "root, a one-sided gap from 0 to 1.5° (the support of the wire spring touching one side "
        "of its slot at zero pitch, the other side 1.5° away; blade-file fields "
        "`root.freeplay_half_width` 0.75°, `root.freeplay_centre` 0.75°).",
        "",
        "### Describing function, θ₀ = 0, type 1 (Fig. 8)",
        "",
        f"Curve 1 (U_cr against K_φe) has its minimum near {fmt(lowest, 1, ' m/s')}, so no LCO "
        "exists below that speed (paper: no limit cycle observed below 9 m/s, Fig. 13). Above it "
        "each speed has an unstable small-amplitude branch and a stable large-amplitude branch.",
        "",
        f"At 10.5 m/s: stable μ = {fmt(stable_mu, 2)}, unstable branch at φ_L = "
        f"{fmt(None if unstable_amp is None else math.degrees(unstable_amp), 2, '°')}. Time "
        "integration from φ_r(0) = 3.5° (squares in the plot) lands on the stable branch: "
        + ", ".join(f"{u:g} m/s μ = {mu:.2f}" for u, mu in simulated) + ".",
        "",
        "![mu](figures/model_II_freeplay_mu.png)",
        "",
        "### Initial-condition sensitivity, θ₀ = 0, U = 10.5 m/s",
        "",
        "Paper: φ_r(0) = 1° converges to a static equilibrium; φ_r(0) > 1.5° reaches a limit cycle.",
        "",
        "| freeplay reading | φ_r(0) | settled motion | amplitude | mean |",
        "|---|---|---|---|---|",
        *ic_rows(),
        "",
        "The smallest pluck (φ_r(0) = 1-3° in 0.1° steps, 8 s runs) that reaches the large limit "
        f"cycle (amplitude above {math.degrees(LARGE_LCO):.1f}°) at 10.5 m/s: "
        + ", ".join(f"{k}: {fmt(v, 1, '°')}" for k, v in thresholds.items())
        + " (paper: between 1° and 1.5°). Below it every pluck settles beside a band edge, "
        "static or in a small oscillation about the rest point (whether the classifier calls "
        "that small motion static or an LCO varies from pluck to pluck). The large LCO's "
        "unstable branch scales with the half-width, so halving the band halves the threshold.",
        "",
        "### Forced freeplay response (Fig. 14): θ_c = 1°, Ω = 4.3 Hz, θ₀ = 5°, U = 9 m/s, zero ICs",
        "",
        "Paper: PSD peaks at 4.3 Hz and a dominant 11.8 Hz (theory; 11.25 Hz test), the freeplay LCO.",
        "",
        "| reading | freeplay edge crossings in 20 s | flap PSD peaks (Hz, relative height) |",
        "|---|---|---|",
        *[f"| {label} | {peaks[label + ' crossings']} | "
          + ", ".join(f"{f_:.2f} ({h:.2f})" for f_, h in peaks[label]) + " |"
          for label in FREEPLAY_READINGS],
        "",
        "![psd](figures/model_II_freeplay_forced_psd.png)",
        "",
        "With the half-width reading the nose-up aerodynamic moment at θ₀ = 5° presses the root "
        "against the band edge harder than the cam motion demands, so the gap never opens after "
        "the start-up transient and the response is linear (only 4.3 Hz). With a 1.5° gap (full "
        "width, centred or one-sided) the gap opens every cycle and the freeplay LCO dominates "
        "the spectrum, as in the paper, at a frequency about 9 % below the paper's theory (the "
        "linear flutter frequency is 12 % low as well, section 1).",
        "",
        "### The evidence, reading by reading",
        "",
        "| observation (paper) | " + " | ".join(FREEPLAY_READINGS) + " |",
        "|---|" + "---|" * len(FREEPLAY_READINGS),
        *[f"| {name} | " + " | ".join(f"{value} ({verdict})" for value, verdict in cells) + " |"
          for name, cells in evidence],
        "",
        "Each reading reproduces two of the four, and **no single reading reproduces Figs. 8, 12 "
        "and 14 together in this model**. The rest position of Fig. 12 puts the upper band edge "
        "near 1.5° from the aerodynamic zero (half-width or one-sided gap); the Fig. 14 spectrum "
        "needs a 1.5° gap (full width or one-sided gap); the pluck threshold of Fig. 8 needs the "
        "large LCO's unstable branch within 1-1.5° of the pluck, which only the centred 1.5° gap "
        "gives (the one-sided gap comes to 2.2°: the aerodynamic zero sits on its lower edge, so "
        "the large LCO is entered from one side only). The aperiodic motion appears with the "
        "half-width reading only ([maps/chaos_search.md](maps/chaos_search.md)). The paper's "
        "equations (Eqs. 4 and 17) decide the default: half-width. The campaigns (03, 04) and maps "
        "that reproduce Figs. 8 and 14 use the full width and say so; the one-sided gap is the "
        "reading that keeps Fig. 12's rest position and Fig. 14's spectrum together.",
        "",
        "### Aperiodic and chaotic motion (Figs. 9-12), φ_r(0) = 2°",
        "",
        "| type | U | settled motion | mean root pitch | amplitude | peak scatter |",
        "|---|---|---|---|---|---|",
        *[f"| {typ} | {u:g} m/s | {st} | {mean:.3f}° | {amp:.3f}° | {sc:.3f} |"
          for typ, rows in chaos.items() for (u, st, mean, amp, sc) in rows],
        "",
        "The rest position of Eq. 17, the static solution beside the upper band edge at 9.5 m/s "
        "(type 1): " + ", ".join(f"{k}: {v:.3f}°" for k, v in rest.items())
        + " (paper: φ_p+ = 1.6°). "
        "The motion stays about the rest point next to the band edge (paper: φ_p+ = 1.6°). The "
        "signal-analysis issue adds the spectral and chaos metrics needed to compare type 0 and "
        "type 1 as the paper's Fig. 12 does.",
        "",
    ]


def forced_section(out: dict, lines: list[str]) -> None:
    m2 = load_blade(BLADE)
    freqs = np.arange(2.0, 30.01, 0.25)
    resp = {}
    for typ in (1, 0):
        resp[f"type {typ}, linearized"] = forced_response(m2, freqs, geometric_nonlinearity=typ == 1)
    resp["type 1, time domain"] = forced_response(m2, np.arange(2.0, 30.01, 1.0), method="time",
                                                  duration=4.0, settle=2.5)
    for channel, scale, unit in (("tip_flap", 1e3, "[mm]"), ("tip_twist", 180 / math.pi, "[deg]"),
                                 ("tip_lag", 1e3, "[mm]")):
        plot_forced(resp, channel, FIG / f"model_II_forced_{channel}.png", scale, unit,
                    f"θ_c = 1°, θ₀ = 5°, U = 15.6 m/s: {channel} (Fig. 4)")
    lin1 = resp["type 1, linearized"]
    twist_peak = float(lin1.frequency[np.argmax(lin1.amplitude["tip_twist"])])
    exceeded = resp["type 1, time domain"].frequency[resp["type 1, time domain"].exceeded]
    out["forced"] = {"twist_peak_hz": twist_peak, "time_domain_exceeded_hz": exceeded.tolist()}
    # Figs. 5-7: θ₀ = 10°, θ_c = 0.5°, Ω = 14.5 Hz, U = 10.6 m/s
    system = BladeSystem(m2, OperatingPoint(airspeed=10.6, setting_angle=10 * DEG),
                         Excitation(pitch=Sine(0.5 * DEG, 14.5, phase=math.pi / 2)))
    eq = solve_static(system)
    r = simulate(system, 8.0, initial_state=eq.state)
    x = r.channel("tip_twist")[3000:]
    freq, psd = welch(x - x.mean(), fs=1000.0, nperseg=4096)
    idx, _ = find_peaks(psd, height=1e-3 * psd.max())
    top = sorted(idx, key=lambda i: -psd[i])[:3]
    out["fig5"] = [(float(freq[i]), float(psd[i] / psd.max())) for i in top]
    lines += [
        "## 5. Forced response (Figs. 4-7)",
        "",
        "Pitch-cam excitation θ_c = 1° through the spring support, θ₀ = 5°, U = 15.6 m/s: "
        "linearised about the static equilibrium (the paper's procedure) for type 1 and type 0, "
        "and the type 1 nonlinear time integration.",
        "",
        f"* The twist response peaks at {twist_peak:.2f} Hz (paper: first twist natural frequency "
        "17.2-18.3 Hz).",
        "* The time integration exceeds the 40° safety limit at "
        + (", ".join(f"{f_:g}" for f_ in exceeded) or "no") + " Hz; the paper has no test data "
        "at 17.2-18.3 Hz for the same reason.",
        "* Type 0 and type 1 differ most near the lag frequency (23.5 Hz), as the paper notes.",
        "",
        "![flap](figures/model_II_forced_tip_flap.png) ![twist](figures/model_II_forced_tip_twist.png)",
        "![lag](figures/model_II_forced_tip_lag.png)",
        "",
        "θ₀ = 10°, θ_c = 0.5°, Ω = 14.5 Hz, U = 10.6 m/s (Figs. 5-7): tip-twist PSD peaks "
        + ", ".join(f"{f_:.2f} Hz ({h:.3f})" for f_, h in out["fig5"])
        + ": periodic, dominated by the excitation, as in the paper.",
        "",
    ]


def identification_section(out: dict, lines: list[str]) -> None:
    """Signal analysis on simulated test data: plucks at 15-24 m/s against the eigenvalues."""
    from blade_analysis.plots import plot_vg_vf_measured
    from blade_analysis.points import FlutterMonitor, TestPoint, analyze_point

    m2 = load_blade(BLADE)
    speeds = [15.0, 18.0, 21.0, 24.0]
    eig = flutter_search(m2, np.arange(12.0, 26.01, 0.5))
    col = eig.flutter_mode
    rng = np.random.default_rng(0)
    channels = ("tip_twist", "tip_flap", "tip_lag", "root_pitch")
    monitor = FlutterMonitor()
    rows, history = [], []
    for k, u in enumerate(speeds):
        system = BladeSystem(m2, OperatingPoint(airspeed=u))
        r = simulate(system, 3.0, initial_state=system.pluck_state(1.0 * DEG))
        data = {c: r.channel(c) + 1e-5 * rng.standard_normal(r.time.size) for c in channels}
        result = analyze_point(TestPoint(k, u, 1000.0, r.time, data))
        monitor.add(result)
        i = int(np.argmin(np.abs(eig.airspeeds - u)))
        f_ref, z_ref = float(eig.frequency[i, col]), float(eig.damping[i, col])
        mode = min(result.modes, key=lambda m: abs(m.frequency - f_ref))
        rows.append((u, mode, f_ref, z_ref))
        summary = monitor.predictions()
        history.append((u, {p["method"]: p for p in summary["predictions"]}))
    zw = history[-1][1]["Zimmerman-Weissenburger"]
    out["identification"] = {
        "points": [{"airspeed": u, "frequency": m.frequency, "damping": m.damping_ratio,
                    "eigen_frequency": f, "eigen_damping": z} for u, m, f, z in rows],
        "zw_speed": zw["speed"], "zw_std": zw["speed_std"], "eigen_flutter_speed": eig.flutter_speed,
        "history": [(u, {k: v["speed"] for k, v in h.items()}) for u, h in history]}
    plot_vg_vf_measured(monitor.tracks(), FIG / "model_II_identified_vg_vf.png",
                        theory=(eig.airspeeds, eig.frequency, eig.damping),
                        predictions={"Z-W": zw["speed"]},
                        title="model II: identified from plucks (markers) vs eigenvalues (grey)")
    lines += [
        "## 6. Signal analysis on simulated test data (plucks, model II)",
        "",
        "A 1° pluck at each of U = 15, 18, 21, 24 m/s (θ₀ = 0, 3 s, 1 kHz, sensor noise 1e-5 on "
        "each of tip twist, flap, lag and root pitch), analysed by the analyzer's per-point code "
        "(`blade_analysis.points.analyze_point`: stabilised matrix pencil on the four channels). "
        "The flutter-critical mode (the one that crosses at the eigen flutter speed) against the "
        "core's eigenvalues:",
        "",
        "| U [m/s] | f identified [Hz] | f eigen [Hz] | Δf | ζ identified | ζ eigen | Δζ |",
        "|---|---|---|---|---|---|---|",
    ]
    for u, m, f, z in rows:
        lines.append(f"| {u:g} | {m.frequency:.3f} ± {m.frequency_std:.3f} | {f:.3f} | "
                     f"{pct(m.frequency, f)} | {m.damping_ratio:.4f} ± {m.damping_std:.4f} | "
                     f"{z:.4f} | {m.damping_ratio - z:+.4f} |")
    lines += [
        "",
        "Flutter-speed predictions as the tunnel steps up (empty: the estimator refuses or finds "
        "no crossing ahead):",
        "",
        "| after U [m/s] | damping extrapolation | Zimmerman-Weissenburger | envelope function |",
        "|---|---|---|---|",
    ]
    for u, h in history:
        cells = [fmt(h[m]["speed"], 2, " m/s") if h[m]["speed"] else "—"
                 for m in ("damping extrapolation", "Zimmerman-Weissenburger", "envelope function")]
        lines.append(f"| {u:g} | " + " | ".join(cells) + " |")
    lines += [
        "",
        f"**Z-W from the four points: {fmt(zw['speed'], 2, ' m/s')} ± {fmt(zw['speed_std'], 2)} "
        f"against the eigen flutter speed {eig.flutter_speed:.2f} m/s "
        f"({pct(zw['speed'], eig.flutter_speed)}; the requirement is 5 %).** Model II's flutter is "
        "a hump mode: the torsion damping rises up to 24 m/s and collapses only near 25 m/s, so the "
        "damping extrapolation declines (\"not applicable\": the damping rises with airspeed) and the "
        "envelope function (which follows the least damped decay) finds no crossing ahead of "
        "24 m/s, and says so, while the Z-W margin, built on the frequency "
        "coalescence of flap 1 and torsion 1, sees it coming. This is Dimitriadis & Cooper's "
        "(2001) finding on hard flutter.",
        "",
        "![identified V-g](figures/model_II_identified_vg_vf.png)",
        "",
    ]


def synthetic_section(out: dict, lines: list[str]) -> None:
    """Analysis on synthetic records with known answers (issue 15): phantom modes and the
    motion-class confusion matrix, from ``blade_analysis.synthetic`` (the tests' generators)."""
    from blade_analysis import modal
    from blade_analysis.synthetic import (FS, MOTION_CLASSES, NOISE_LEVELS, TRIALS,
                                          modal_noise_statistics, mode_interval_coverage,
                                          motion_confusion, prediction_coverage, white_noise)

    stats = [modal_noise_statistics("mp", 200), modal_noise_statistics("era", 50)]
    coverage = [mode_interval_coverage("mp", 60), mode_interval_coverage("era", 20),
                mode_interval_coverage("mp", 60, bootstrap=0)]
    ssi_modes = sum(len(modal.identify_output_only(white_noise(seed), FS)) for seed in range(200))
    matrix = motion_confusion()
    predictors = {(kind, method): [prediction_coverage(kind, method, n, z, trials=40)
                                   for n in (3, 5, 8) for z in (0.001, 0.003)]
                  for kind, method in (("binary", "zw"), ("blade", "zw"), ("soft", "damping"))}
    declined = {kind: prediction_coverage(kind, "damping", 5, 0.001, trials=20)
                for kind in ("binary", "blade")}
    out["synthetic_predictors"] = {f"{k[0]}/{k[1]}": v for k, v in predictors.items()}
    out["synthetic"] = {"modal": stats, "ssi_noise_modes": ssi_modes, "coverage": coverage,
                        "motion": {f"{k[0]} @ {k[1]:g}": dict(v) for k, v in matrix.items()}}
    lines += [
        "## 7. Analysis on synthetic records with known answers",
        "",
        "Cases unlike analysis.md §6, over many seeds (`blade_analysis.synthetic`; asserted by "
        "`tests/unit/blade_analysis/test_phantom_modes.py` and `test_motion_confusion.py`).",
        "",
        "**Modal identification on noise.** White noise: 4 channels, 4 s at 1 kHz. Noisy decays: "
        "3 modes (4.3, 11.6, 23 Hz ± 10 %, ζ 0.5-4 %, random shapes over 4 channels), 2 s, white "
        "sensor noise 2-10 % of each channel's RMS. A phantom is an identified mode more than 2 % "
        "from every true one. Before the signal-rank anchoring (`blade_analysis.modal`), 35 of 40 "
        "white-noise records gave a \"mode\" by matrix pencil and 39 of 40 by ERA, and 7 (MP) and "
        "11 (ERA) phantoms came out of 40 noisy decays.",
        "",
        "| method | white-noise records | modes found in them | noisy decays | phantoms | true modes missed | worst Δf/f | worst Δζ |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for st in stats:
        lines.append(f"| {st['method']} | {st['noise_trials']} | {st['noise_modes']} | "
                     f"{st['trials']} | {len(st['phantoms'])} | {len(st['missed'])} | "
                     f"{100 * st['worst_frequency_error']:.3f} % | "
                     f"{st['worst_damping_error']:.4f} |")
    lines.append(f"| ssi-cov (output-only) | 200 | {ssi_modes} | — | — | — | — | — |")
    lines += [
        "",
        "The tests assert 0 modes on noise, 0 phantoms, no missed mode, |Δf/f| < 0.5 % and "
        "|Δζ| < 0.002.",
        "",
        "**Mode intervals.** How often the 90 % interval (±1.645 standard errors) of each "
        "identified mode holds the true frequency and damping, over the 3 modes of noisy decays "
        "of other seeds (500 on). The test allows 0.84-0.97 (binomial σ ≈ 0.022 over 180).",
        "",
        "| method | uncertainty | modes | f covered | ζ covered |",
        "|---|---|---|---|---|",
    ]
    for c in coverage:
        how = (f"residual bootstrap ({c['bootstrap']} replicas) or order scatter"
               if c["bootstrap"] else "scatter over model orders only (as before)")
        lines.append(f"| {c['method']} | {how} | {c['modes']} | {c['frequency']:.3f} | "
                     f"{c['damping']:.3f} |")
    lines += [
        "",
        "**Motion classes.** Each generator's record with white sensor noise of 0-5 % of its "
        f"RMS, {TRIALS} seeds per cell; the cell counts the records given their own class "
        "(periodic ones with the right period) and names any other answer. Windows: 10 s "
        "(periodic, period-2, quasi-periodic), 20 s (Rössler, random) and 40 s (Duffing-Ueda at "
        "5 Hz): telling chaos from random motion needs ≥ 100 section points, and a shorter "
        "record is called indeterminate.",
        "",
        "| class | " + " | ".join(f"noise {100 * n:g} %" for n in NOISE_LEVELS) + " |",
        "|---|" + "---|" * len(NOISE_LEVELS),
    ]
    for name in MOTION_CLASSES:
        cells = []
        for n in NOISE_LEVELS:
            tally = matrix[(name, n)]
            other = ", ".join(f"{v} {k}" for k, v in sorted(tally.items()) if k != "ok")
            cells.append(f"{tally['ok']}/{TRIALS}" + (f" ({other})" if other else ""))
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    lines += [
        "",
        "Before this classifier, a period-1 LCO with 1 % noise was called random, period-2 with "
        "5 % chaotic, and two incommensurate tones chaotic.",
        "",
        "**Flutter prediction intervals.** Subcritical sequences of 3, 5 or 8 airspeeds from "
        "40-60 % to 80-95 % of V_F, damping noise σ_ζ = 0.001 or 0.003 and frequency noise "
        "0.02 Hz (stated to the predictors as the inputs' uncertainty), 40 trials per cell: the "
        "2-DOF typical section of AT-6 (coalescence flutter at 8.528 m/s), model II's flap 1 and "
        "torsion 1 from the core's eigenvalues (25.69 m/s), and a soft single-mode flutter "
        "ζ = ζ₀(1 − (q/q_F)^p), p 0.7-1.5. Coverage: how often speed ± 1.645 σ held the true "
        "V_F (the test requires ≥ 0.85 over each row's 240 trials); high: predictions labelled "
        "high confidence, and the largest error among them (the test requires ≤ 5 %).",
        "",
        "| sequence | predictor | coverage per cell (n = 3, 5, 8 × σ_ζ = 0.001, 0.003) | pooled | high | worst high error |",
        "|---|---|---|---|---|---|",
    ]
    for (kind, method), cells in predictors.items():
        pred = sum(c["predicted"] for c in cells)
        pooled = sum(c["coverage"] * c["predicted"] for c in cells) / pred
        per = ", ".join(f"{c['coverage']:.2f}" for c in cells)
        name = {"zw": "Zimmerman-Weissenburger", "damping": "damping extrapolation"}[method]
        lines.append(f"| {kind} | {name} | {per} | {pooled:.3f} ({pred}) | "
                     f"{sum(c['high'] for c in cells)} | "
                     f"{100 * max(c['worst_high_error'] for c in cells):.1f} % |")
    lines += [
        "",
        "Damping extrapolation on the two coalescence cases (5 points, σ_ζ = 0.001, 20 trials): "
        + "; ".join(f"{k}: " + ", ".join(f"{v} {why}" for why, v in sorted(c["declined"].items()))
                    for k, c in declined.items())
        + " (a hump mode: the damping rises before it falls). Z-W is slightly overconfident "
        "with 3 points and little noise, where the quadratic F(q) passes exactly through the "
        "points (the first cells). The envelope function is not in this table: it predicts "
        "from time records, not from pole sequences.",
        "",
    ]


def turbulence_section(out: dict, lines: list[str]) -> None:
    """Output-only identification on tunnel turbulence (issue 15, part 5): the flutter search
    of ``blade_analysis.synthetic.turbulence_flutter_search`` over six seeds."""
    from blade_analysis.synthetic import TURBULENCE_SPEEDS, turbulence_flutter_search

    seeds = range(1, 7)
    table, errors, zw_errors = [], [], []
    for seed in seeds:
        rows, summary, flutter_speed = turbulence_flutter_search(seed)
        cells = []
        for _u, _f, z, found, _r in rows:
            cells.append("—" if found is None else f"{found - z:+.4f}")
            if found is not None:
                errors.append(found - z)
        zw = summary.prediction("Zimmerman-Weissenburger")
        zw_errors.append(None if zw.speed is None else zw.speed / flutter_speed - 1)
        table.append((seed, cells, zw))
    e = np.array(errors)
    out["turbulence"] = {"seeds": list(seeds), "speeds": list(TURBULENCE_SPEEDS),
                         "damping_errors": [c for _s, c, _z in table],
                         "zw": [None if z.speed is None else (z.speed, z.speed_std, z.confidence)
                                for _s, _c, z in table], "flutter_speed": flutter_speed}
    lines += [
        "## 8. Output-only identification on tunnel turbulence",
        "",
        "Model II (type 0, attached flow) buffeted by 0.5 % Dryden turbulence (L_u = 0.2 m), "
        "no plucks, 120 s at each airspeed; the analyzer's per-point analysis (SSI-cov on the "
        "random response) and flutter monitor. Error of the identified damping of the "
        f"flutter-critical mode against the eigenvalues (eigen V_F = {flutter_speed:.2f} m/s); "
        "— where it was not identified (`blade_analysis.synthetic.turbulence_flutter_search`; "
        "`tests/unit/blade_analysis/test_turbulence_flutter_search.py` asserts seeds 1 and 2: "
        "found ≥ 6 of 7, worst ≤ 0.025, RMS ≤ 0.01, V_F within 5 %).",
        "",
        "| seed | " + " | ".join(f"{u:g} m/s" for u in TURBULENCE_SPEEDS)
        + " | Z-W V_F [m/s] | error |",
        "|---|" + "---|" * len(TURBULENCE_SPEEDS) + "---|---|",
    ]
    for (seed, cells, zw), err in zip(table, zw_errors):
        pred = "—" if zw.speed is None else f"{zw.speed:.2f} ± {zw.speed_std:.2f} ({zw.confidence})"
        lines.append(f"| {seed} | " + " | ".join(cells) + f" | {pred} | "
                     + ("—" if err is None else f"{100 * err:+.1f} %") + " |")
    lines += [
        "",
        f"Found at {e.size} of {len(table) * len(TURBULENCE_SPEEDS)} points; damping error "
        f"RMS {np.sqrt(np.mean(e ** 2)):.4f}, mean {np.mean(e):+.4f}, worst "
        f"{np.max(np.abs(e)):.4f}; {int(np.sum(np.abs(e) <= 0.01))} of {e.size} within 0.01. "
        "The shipped campaign "
        "[07](campaigns/07_model_II_turbulence_flutter_search/report.md) runs the same search "
        "through the ROS nodes (one realisation, with the ramps between points).",
        "",
    ]


def observations_section(out: dict, lines: list[str]) -> None:
    """Every observation of the paper, its theory and test values where given, this project's
    value and pass/fail (issue 19): 10 % for speeds and frequencies, the same outcome for
    motions. Built from the results of the sections above (``out``)."""
    def pct_diff(ours, ref):
        return None if ours is None or ref is None else 100.0 * (ours / ref - 1.0)

    def verdict(ours, refs, tol=10.0):
        diffs = [pct_diff(ours, r) for r in refs if r is not None]
        if ours is None or not diffs:
            return "fail" if ours is None else "—"
        return "pass" if min(abs(d) for d in diffs) <= tol else "fail"

    def num(x, unit):
        return "—" if x is None else f"{x:.2f} {unit}"

    rows = []
    fl = out["flutter"]
    conv = fl["convergence"]
    for name, ours, theory, test, unit in (
            ("model II U_cr, N = 2 (Case A)", fl["speed"], 25.7, 28.51, "m/s"),
            ("model II f_cr, N = 2", fl["frequency"], 15.8, 16.25, "Hz"),
            ("model II U_cr, N = 3", conv["N = 3, NN = 4"][0], 26.1, None, "m/s"),
            ("model I U_cr (Table 1 as printed)", out["model_I_flutter"]["speed"], 65.5, None,
             "m/s")):
        rows.append((name, num(theory, unit), num(test, unit), num(ours, unit),
                     verdict(ours, [theory, test])))
    stall = out["stall_lco"]
    for theta, typ, onset, divergence in ((1, 1, None, 25.1), (1, 0, None, 25.35),
                                          (5, 1, 22.5, 23.2), (5, 0, 23.0, 23.7),
                                          (10, 1, 14.0, 16.25), (10, 0, 14.2, 17.3)):
        ours_onset, ours_div = stall[f"theta0={theta} type={typ}"]
        if onset is not None:
            test = 20.25 if (theta, typ) == (5, 1) else None
            rows.append((f"θ₀ = {theta}°, type {typ}: stall LCO onset (Fig. 3)", num(onset, "m/s"),
                         num(test, "m/s") + (" (LCO seen 20.25-22)" if test else ""),
                         num(ours_onset, "m/s"), verdict(ours_onset, [onset])))
        rows.append((f"θ₀ = {theta}°, type {typ}: divergence (Fig. 3)", num(divergence, "m/s"), "—",
                     num(ours_div, "m/s"), verdict(ours_div, [divergence])))
    fp = out["freeplay"]
    rows.append(("freeplay: lowest LCO speed (Figs. 8, 13)", "—", "9 m/s (none seen below)",
                 num(fp["lowest_lco_speed"], "m/s"), verdict(fp["lowest_lco_speed"], [9.0])))
    for reading, entries in fp["initial_condition"].items():
        large = {pluck: amp > math.degrees(LARGE_LCO) for pluck, _status, amp, _mean in entries}
        same = large.get(1.0) is False and large.get(2.0) is True

        def outcome(pluck):
            return "large LCO" if large.get(pluck) else "beside the band edge"

        rows.append((f"freeplay, 10.5 m/s, {reading}: φ_r(0) = 1° decays, 2° gives an LCO "
                     "(Fig. 8)", "1°: static, 2°: LCO", "the same",
                     f"1°: {outcome(1.0)}, 2°: {outcome(2.0)} (threshold "
                     f"{fmt(fp['pluck_threshold_deg'][reading], 1, '°')})",
                     "pass" if same else "fail"))
        rest = fp["rest_position_deg"][reading]
        rows.append((f"freeplay, {reading}: rest position φ_p+ beside the band, the static "
                     "solution of Eq. 17 at 9.5 m/s (Fig. 12)",
                     "—", "1.6°", num(rest, "°"), verdict(rest, [1.6])))
        peaks = fp["forced_peaks"][reading]
        dominant = max(peaks, key=lambda p: p[1])[0] if peaks else None
        rows.append((f"Fig. 14, {reading}: dominant flap PSD peak (4.3 Hz drive)", "11.8 Hz",
                     "11.25 Hz", num(dominant, "Hz"), verdict(dominant, [11.8, 11.25])))
    chaos = fp["chaos"]
    aperiodic = [f"type {k}, {u:g} m/s: {status}" for k, pts in chaos.items()
                 for u, status, *_ in pts]
    found = any(status in ("chaotic", "quasi-periodic", "random") for pts in chaos.values()
                for _u, status, *_ in pts)
    rows.append(("freeplay, θ₀ = 0, φ_r(0) = 2°, 9.5 and 10.5 m/s exactly: aperiodic / chaotic "
                 "(Figs. 9-12)", "aperiodic, chaotic", "the same", "; ".join(aperiodic),
                 "pass" if found else "fail"))
    search_file = DOCS / "maps" / "chaos_search.json"
    if search_file.exists() and BLADE == "model_II":
        search = json.loads(search_file.read_text())
        where = []
        for value in search.values():
            odd = [u for u in value["unusual"] if u["motion_class"] in
                   ("quasi-periodic", "chaotic", "random")]
            if odd:
                speeds = sorted({u["airspeed"] for u in odd})
                plucks = sorted({u["initial_root_pitch_deg"] for u in odd})
                where.append(f"type {value['type']}, {value['reading']}: {len(odd)} "
                             f"{'/'.join(sorted({u['motion_class'] for u in odd}))} at "
                             f"{speeds[0]:g}-{speeds[-1]:g} m/s, φ_r(0) {plucks[0]:g}-{plucks[-1]:g}°")
        type1 = sum(v["aperiodic"] for v in search.values() if v["type"] == 1)
        type0 = sum(v["aperiodic"] for v in search.values() if v["type"] == 0)
        rows.append(("freeplay, θ₀ = 0: aperiodic motion in the neighbourhood (U 9-11 m/s × "
                     "φ_r(0) 1-3°), more in type 1 than type 0 (Figs. 9-12; "
                     "[maps/chaos_search.md](maps/chaos_search.md))", "aperiodic, chaotic",
                     "the same", ("; ".join(where) if where else "none")
                     + f" (type 1: {type1}, type 0: {type0})",
                     "pass" if type1 > 0 and type1 >= type0 else "fail"))
    twist = out["forced"]["twist_peak_hz"]
    rows.append(("forced pitch, θ₀ = 5°, 15.6 m/s: first twist frequency (Fig. 4)",
                 "17.2-18.3 Hz", "no data there", num(twist, "Hz"),
                 "pass" if twist is not None and 17.2 * 0.9 <= twist <= 18.3 * 1.1 else "fail"))
    fig5 = out["fig5"]
    dominant5 = max(fig5, key=lambda p: p[1])[0] if fig5 else None
    rows.append(("forced pitch, θ₀ = 10°, 14.5 Hz, 10.6 m/s: periodic, first-mode dominated "
                 "(Figs. 5-7)", "periodic at 14.5 Hz", "agreement", num(dominant5, "Hz"),
                 verdict(dominant5, [14.5])))
    passed = sum(r[4] == "pass" for r in rows)
    out["observations"] = [dict(zip(("observation", "theory", "test", "ours", "verdict"), r))
                           for r in rows]
    variant_note = []
    variant_file = DOCS / "variants" / "model_II_low_re_stall.json"
    if BLADE == "model_II" and variant_file.exists():
        theirs = {o["observation"]: o["verdict"]
                  for o in json.loads(variant_file.read_text())["observations"]}
        mine = {r[0]: r[4] for r in rows}
        gained = [k for k in mine if mine[k] != "pass" and theirs.get(k) == "pass"]
        lost = [k for k in mine if mine[k] == "pass" and k in theirs and theirs[k] != "pass"]
        absent = [k for k in mine if k not in theirs]
        variant_note = [
            "",
            f"With the low-Reynolds-number stall variant `model_II_low_re_stall` (α_st 10.21°, "
            f"stall width 5°, fitted to the θ₀ = 10° type 1 speeds: "
            f"[calibrations/model_II_theta10_stall](calibrations/model_II_theta10_stall/report.md); "
            f"[stall_study.md](stall_study.md)) in place of model_II, "
            f"{sum(v == 'pass' for v in theirs.values())} of {len(theirs)} pass "
            f"([variants/model_II_low_re_stall.md](variants/model_II_low_re_stall.md), "
            f"generated by `docs/make_validation.py --blade model_II_low_re_stall`). It gains: "
            f"{'; '.join(gained) if gained else 'none'}. It loses: "
            f"{'; '.join(lost) if lost else 'none'}."
            + (f" Not evaluated for the variant: {'; '.join(absent)}." if absent else "")
            + " The default keeps α_st = 13°, the value the "
            "paper states from its static data; the variant is the alternative its θ₀ = 10° "
            "dynamics point to (a stall angle that falls with the Reynolds number would "
            "reconcile the two; this model has one polar).",
        ]
    lines += [
        "## 9. Every observation of the paper",
        "",
        "One row per observation (paper theory and test where given), this project's value with "
        "the shipped blade files, and the verdict: within 10 % of the paper's theory or test "
        "for speeds and frequencies, the same outcome for motions. All three freeplay readings are "
        f"listed where they differ. {passed} of {len(rows)} pass.",
        "",
        "| observation | paper, theory | paper, test | this project | verdict |",
        "|---|---|---|---|---|",
    ]
    lines += [f"| {a} | {b} | {c} | {d} | {e} |" for a, b, c, d, e in rows]
    lines += variant_note
    lines.append("")


def main(argv: list[str] | None = None) -> None:
    """The full report for model_II, or with ``--blade NAME`` the sections that depend on the
    model II file (flutter, Fig. 3, freeplay, forced response, every observation) for a variant,
    written to docs/variants/NAME.md with its figures beside it."""
    import argparse

    global BLADE, FIG
    parser = argparse.ArgumentParser(prog="docs/make_validation.py")
    parser.add_argument("--blade", default="model_II",
                        help="a shipped blade name or a YAML file in place of model_II")
    args = parser.parse_args(argv)
    BLADE = args.blade
    variant = BLADE != "model_II"
    name = Path(BLADE).stem
    if variant:
        FIG = DOCS / "variants" / "figures" / name
        sections = (flutter_section, lco_section, freeplay_section, forced_section,
                    observations_section)
    else:
        sections = (flutter_section, statics_section, lco_section, freeplay_section,
                    forced_section, identification_section, synthetic_section,
                    turbulence_section, observations_section)
    FIG.mkdir(parents=True, exist_ok=True)
    start = time.perf_counter()
    out: dict = {}
    body: list[str] = []
    for section in sections:
        section(out, body)
    elapsed = time.perf_counter() - start
    command = "docs/make_validation.py" + (f" --blade {BLADE}" if variant else "")
    head = [
        "# Validation against Tang & Dowell (1993)" + (f": variant `{BLADE}`" if variant else ""),
        "",
        f"Generated by `{command}` "
        f"({elapsed:.0f} s on {platform.machine()} with Python {platform.python_version()}); do not edit "
        "by hand. Paper values are from the paper's text (physics.md §8). Defaults are those of the "
        "shipped blade files (physics.md's recommended readings); every departure is named where "
        "it is used. The tests in `tests/unit/blade_sim/test_theory.py`, `test_describing.py`, "
        "`test_sweeps.py` and `test_validation.py` assert the claims marked here.",
        "",
    ]
    if variant:
        head += [f"Model II is replaced by `{BLADE}` throughout; model I is unchanged. Only the "
                 "sections that depend on the model II file are rerun; the figures are in "
                 f"`figures/{name}/`. Compare with the shipped model in "
                 "[../validation.md](../validation.md).", ""]
        target = DOCS / "variants" / f"{name}.md"
        # figure links relative to docs/variants/
        body = [line.replace("](figures/", f"](figures/{name}/") for line in body]
    else:
        target = DOCS / "validation.md"
    target.write_text("\n".join(head + body) + "\n", encoding="utf-8")
    target.with_suffix(".json").write_text(json.dumps(out, indent=1, default=str) + "\n",
                                           encoding="utf-8")
    print(f"wrote {target.relative_to(DOCS.parent)} in {elapsed:.0f} s", file=sys.stderr)


if __name__ == "__main__":
    main()
