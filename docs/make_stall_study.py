"""Regenerate docs/stall_study.md and docs/stall_study.json: what it takes to move the θ₀ = 10°
stall LCOs of Fig. 3 to the paper's speeds (issue 19).

For every variant of an uncertain input (the static polar at the rig's low Reynolds number, the
ONERA stall coefficients, the inflow angle, damping), the θ₀ = 10° sweep of docs/validation.md
§3 is rerun for type 1 and type 0: model II, stall on, pluck φ_r(0) = 1° from the static
equilibrium, 6 s per point with the last 2 s classified, 10-26 m/s in 0.5 m/s steps. Every
number is computed here; only the paper's values (Fig. 3) are typed in.

Run:  ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST .venv/bin/python docs/make_stall_study.py
(about a minute on two cores).
"""

from __future__ import annotations

import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from blade_sim import BladeSystem, OperatingPoint, load_blade
from blade_sim.polar_fit import LIFT_CURVE_SLOPE, inline_polar
from blade_sim.statics import solve_static
from blade_tunnel.sweeps import lco_sweep, onset_and_divergence

DOCS = Path(__file__).resolve().parent
DEG = math.pi / 180.0
#: Fig. 3, θ₀ = 10°: (onset, divergence) [m/s] of the paper's theory.
PAPER = {1: (14.0, 16.25), 0: (14.2, 17.3)}
#: The other rows of Fig. 3: (onset or None, divergence) [m/s], theory.
FIG3_OTHER = {(1, 1): (None, 25.1), (1, 0): (None, 25.35), (5, 1): (22.5, 23.2),
              (5, 0): (23.0, 23.7)}
TOLERANCE = 0.15     # the 15 %
SPEEDS = np.arange(10.0, 26.01, 0.5)


def polar(stall_angle_deg: float = 13.0, slope_scale: float = 1.0, **fit: float) -> dict:
    """The shipped parametric polar with α_st moved, optionally with every C_l scaled (a lower
    lift-curve slope and C_l,max together, as at low Reynolds number)."""
    table = inline_polar(stall_angle_deg=stall_angle_deg, **fit)
    table["cl"] = [slope_scale * c for c in table["cl"]]
    return {"airfoil.static_polar": table, "airfoil.stall_angle": stall_angle_deg * DEG,
            "airfoil.lift_curve_slope": slope_scale * LIFT_CURVE_SLOPE}


#: (group, label, overrides). The groups are the mechanisms the issue names.
VARIANTS = [
    ("baseline", "shipped model II (α_st 13°, a₀ 5.73/rad, C_l,max 1.32)", {}),
    ("static polar at low Re", "α_st 12°", polar(12.0)),
    ("static polar at low Re", "α_st 11°", polar(11.0)),
    ("static polar at low Re", "α_st 10.5°", polar(10.5)),
    ("static polar at low Re", "α_st 10°", polar(10.0)),
    ("static polar at low Re", "α_st 9°", polar(9.0)),
    ("static polar at low Re", "a₀ and C_l ×0.87 (a₀ 5.0/rad), α_st 13°", polar(13.0, 0.87)),
    ("static polar at low Re", "a₀ and C_l ×0.87, α_st 10°", polar(10.0, 0.87)),
    ("static polar at low Re", "α_st 10°, lift drop Δ_l 0.6", polar(10.0, lift_drop=0.6)),
    ("static polar at low Re", "α_st 10°, lift drop Δ_l 0.2", polar(10.0, lift_drop=0.2)),
    ("static polar at low Re", "α_st 10°, stall width α_w 1°", polar(10.0, stall_width_deg=1.0)),
    ("static polar at low Re", "α_st 10°, stall width α_w 4°", polar(10.0, stall_width_deg=4.0)),
    ("static polar at low Re", "a₀ and C_l ×0.87, α_st 10.5°, α_w 4° (C_l,max 0.95)",
     polar(10.5, 0.87, stall_width_deg=4.0)),
    ("static polar at low Re", "a₀ and C_l ×0.87, α_st 10°, α_w 4° (C_l,max 0.91)",
     polar(10.0, 0.87, stall_width_deg=4.0)),
    ("ONERA stall coefficients", "α_st 10°, r = (0.1 + 0.1ΔC²)² (slower stall states)",
     {**polar(10.0), "onera.stall_r": [0.1, 0.1]}),
    ("ONERA stall coefficients", "α_st 10°, a = 0.1 + 0.1ΔC² (less stall damping)",
     {**polar(10.0), "onera.stall_a": [0.1, 0.1]}),
    ("ONERA stall coefficients", "α_st 10°, e = −0.07ΔC²", {**polar(10.0), "onera.stall_e": [0.0, -0.07]}),
    ("ONERA stall coefficients", "α_st 10°, the paper's literal e form (U2)",
     {**polar(10.0), "onera.stall_e_form": "paper"}),
    ("inflow", "α_st 10°, Eq. 5's inflow angle (U12)", {**polar(10.0), "onera.inflow_angle": "paper"}),
    ("inflow", "α_st 10°, exact inflow angle (U12)", {**polar(10.0), "onera.inflow_angle": "exact"}),
    ("damping", "α_st 10°, structural damping ζ = 1 % (U11)",
     {**polar(10.0), "blade.structural_damping_ratio": 0.01}),
]


def within(ours: float | None, paper: float) -> bool:
    return ours is not None and abs(ours - paper) <= TOLERANCE * paper


def fmt(ours: float | None, paper: float) -> str:
    if ours is None:
        return "none"
    return f"{ours:.1f} ({(ours - paper) / paper * 100:+.0f} %)"


def main() -> None:
    start = time.perf_counter()
    base = load_blade("model_II")
    rows, results = [], []
    for group, label, overrides in VARIANTS:
        model = base.with_overrides(overrides)
        eq = solve_static(BladeSystem(model, OperatingPoint(airspeed=14.0, setting_angle=10 * DEG)))
        alpha14 = float(np.degrees(np.max(eq.angle_of_attack)))
        entry = {"group": group, "variant": label, "static_alpha_14_deg": alpha14}
        cells = []
        passes = 0
        for typ in (1, 0):
            points = lco_sweep(model, SPEEDS, setting_angle=10 * DEG,
                               geometric_nonlinearity=typ == 1, duration=6.0, settle=4.0)
            onset, divergence = onset_and_divergence(points)
            lco = [p.airspeed for p in points if p.status == "lco"]
            p_on, p_div = PAPER[typ]
            ok = within(onset, p_on) and within(divergence, p_div)
            passes += ok
            entry[f"type{typ}"] = {"onset": onset, "divergence": divergence,
                                   "lco_speeds": lco, "within_15_percent": ok}
            cells += [fmt(onset, p_on), fmt(divergence, p_div)]
        results.append(entry)
        rows.append(f"| {group} | {label} | {alpha14:.1f}° | " + " | ".join(cells)
                    + f" | {passes} of 2 |")
        print(f"{label}: {cells}", flush=True)
    # every Fig. 3 row for the variants that pass θ₀ = 10° on both types
    wide_rows = []
    for entry, (_group, label, overrides) in zip(results, VARIANTS):
        if not (label.startswith("shipped") or (entry["type1"]["within_15_percent"]
                                                and entry["type0"]["within_15_percent"])):
            continue
        model = base.with_overrides(overrides)
        cells = []
        entry["fig3"] = {}
        for theta, typ in ((1, 1), (1, 0), (5, 1), (5, 0)):
            points = lco_sweep(model, np.arange(12.0, 30.01, 0.25), setting_angle=theta * DEG,
                               geometric_nonlinearity=typ == 1, duration=6.0, settle=4.0)
            onset, divergence = onset_and_divergence(points)
            entry["fig3"][f"theta0={theta} type={typ}"] = (onset, divergence)
            p_on, p_div = FIG3_OTHER[(theta, typ)]
            cells.append(("none" if onset is None else f"{onset:.2f}") + " / "
                         + ("none" if divergence is None else
                            f"{divergence:.2f} ({(divergence - p_div) / p_div * 100:+.1f} %)"))
        wide_rows.append(f"| {label} | " + " | ".join(cells) + " |")
    wall = time.perf_counter() - start
    best = max(results, key=lambda r: sum(r[f"type{t}"]["within_15_percent"] for t in (1, 0)))
    lines = [
        "# θ₀ = 10° stall study (Fig. 3; issue 19)",
        "",
        "Generated by `docs/make_stall_study.py` "
        f"({platform.python_version()}, {wall:.0f} s); every number is computed from the shipped "
        "model II with the overrides named, except the paper's values (Fig. 3, theory: type 1 "
        "onset 14.0 and divergence 16.25 m/s, type 0 14.2 and 17.3 m/s).",
        "",
        "Method: the θ₀ = 10° sweep of validation.md §3 (stall on, φ_r(0) = 1° from the static "
        "equilibrium, 6 s per point, the last 2 s classified, 10-26 m/s in 0.5 m/s steps). "
        "'Onset' is the first speed with a sustained oscillation, 'divergence' the first that "
        "passes the rig's 40° limit; a variant passes a type when both are within 15 % of the "
        "paper's theory. 'Static α' is the largest strip angle of attack of the static "
        "equilibrium at 14 m/s (the paper's onset).",
        "",
        "The Reynolds number of the rig is 5-15×10⁴ (chord 0.080 m, 9-26 m/s). The low-Re NACA "
        "0012 data the issue names (Sheldahl & Klimas 1981) cannot be read from this machine, so "
        "the polar is varied over the range such data span instead: stall 9-13°, the lift-curve "
        "slope and C_l,max lowered together by 13 %, the post-stall drop and its width.",
        "",
        "| mechanism | variant | static α at 14 m/s | type 1 onset | type 1 divergence | "
        "type 0 onset | type 0 divergence | within 15 % |",
        "|---|---|---|---|---|---|---|---|",
        *rows,
        "",
        "## The rest of Fig. 3 for the variants that pass",
        "",
        "The same sweep at θ₀ = 1° and 5° (12-30 m/s in 0.25 m/s steps), onset / divergence "
        "[m/s] with the divergence against the paper's theory (θ₀ = 1°: 25.1 and 25.35; θ₀ = 5°: "
        "onset 22.5 and 23.0, divergence 23.2 and 23.7):",
        "",
        "| variant | θ₀ 1°, type 1 | θ₀ 1°, type 0 | θ₀ 5°, type 1 | θ₀ 5°, type 0 |",
        "|---|---|---|---|---|",
        *wide_rows,
        "",
        "## What the tables show",
        "",
    ]
    lines += findings(results, best)
    (DOCS / "stall_study.md").write_text("\n".join(lines) + "\n")
    (DOCS / "stall_study.json").write_text(json.dumps(results, indent=1) + "\n")
    print(f"wrote docs/stall_study.md ({wall:.0f} s)")


def findings(results: list[dict], best: dict) -> list[str]:
    """The conclusions, in words computed from the results."""
    base = results[0]
    passing = [r["variant"] for r in results
               if r["type1"]["within_15_percent"] and r["type0"]["within_15_percent"]]
    one_type = [r["variant"] for r in results
                if r["type1"]["within_15_percent"] != r["type0"]["within_15_percent"]]
    no_onset = [r["variant"] for r in results
                if all(r[f"type{t}"]["onset"] is None or r[f"type{t}"]["onset"]
                       == r[f"type{t}"]["divergence"] for t in (1, 0))]
    out = [
        f"* The shipped model stalls too late: its static α at 14 m/s is "
        f"{base['static_alpha_14_deg']:.1f}°, below α_st = 13°, and its θ₀ = 10° instability "
        "follows the linear flutter boundary (validation.md §3).",
        f"* Variants within 15 % of the paper on both types: "
        f"{', '.join(passing) if passing else 'none'}.",
        f"* Variants within 15 % on one type only: {', '.join(one_type) if one_type else 'none'}.",
        f"* Variants with no stall LCO band on either type (the blade goes from static straight "
        f"to divergence, or oscillates only at the divergence speed): "
        f"{', '.join(no_onset) if no_onset else 'none'}.",
    ]
    return out


if __name__ == "__main__":
    main()
