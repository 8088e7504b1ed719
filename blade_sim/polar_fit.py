"""The parametric static NACA 0012 polar shipped as ``naca0012_tang_dowell_fit.csv``.

The paper's own curve fits (its Eqs. 21-22, identified from Ref. 14 data) are not in the text.
This is the recommended fit of physics.md §4.5 (a₀ = 5.73/rad, α_st = 13°, C_l,max ≈ 1.30,
post-stall plateau ≈ 0.9) with one correction: physics.md calls it C¹, but its deficit
ΔC_l = a₀u + Δ_l(1 − e^{−u/α_w}), u = |α| − α_st, starts with slope a₀ + Δ_l/α_w ≈ 17/rad, so the
static lift has a kink at stall. Here u is replaced by the C¹ onset

.. math:: \\tilde u = u^2/(2\\varepsilon)\\ (u<\\varepsilon),\\qquad \\tilde u = u-\\varepsilon/2\\ (u\\ge\\varepsilon),

with ε = 1°, which keeps every deficit and its α-derivative continuous (the e-term of Eq. 9
differentiates ΔC). C_l,max becomes 1.32 at 13.25°.

Regenerate the table with ``python -m blade_sim.polar_fit > blade_sim/data/naca0012_tang_dowell_fit.csv``.
Replace it with measured low-Re data (e.g. Sheldahl & Klimas, SAND80-2114, Re = 1.6e5) by
pointing ``airfoil.static_polar`` at another CSV with the same columns.
"""

from __future__ import annotations

import sys

import numpy as np
from numpy.typing import NDArray

LIFT_CURVE_SLOPE = 5.73  # 1/rad
STALL_ANGLE_DEG = 13.0
ZERO_LIFT_DRAG = 0.012
ATTACHED_DRAG_QUADRATIC = 0.5  # 1/rad^2
LIFT_DROP = 0.40
MOMENT_DROP = 0.10
DRAG_RISE = 0.15
DRAG_SLOPE = 0.6  # 1/rad
STALL_WIDTH_DEG = 2.0
ONSET_BLEND_DEG = 1.0


def tang_dowell_naca0012_fit(alpha_deg: NDArray[np.float64], *, lift_drop: float = LIFT_DROP,
                             stall_width_deg: float = STALL_WIDTH_DEG,
                             stall_angle_deg: float = STALL_ANGLE_DEG) -> NDArray[np.float64]:
    """Static (C_l, C_d, C_m about c/4) at ``alpha_deg``; shape (3, n).

    ``lift_drop`` (Δ_l), ``stall_width_deg`` (α_w) and ``stall_angle_deg`` (α_st) may be varied
    for sensitivity studies (then set ``airfoil.stall_angle`` to match).
    """
    alpha = np.radians(np.asarray(alpha_deg, dtype=float))
    sign = np.sign(alpha)
    u = np.clip(np.abs(alpha) - np.radians(stall_angle_deg), 0.0, None)
    eps = np.radians(ONSET_BLEND_DEG)
    u_smooth = np.where(u < eps, u**2 / (2.0 * eps), u - 0.5 * eps)
    stall = 1.0 - np.exp(-u_smooth / np.radians(stall_width_deg))
    cl = LIFT_CURVE_SLOPE * alpha - sign * (LIFT_CURVE_SLOPE * u_smooth + lift_drop * stall)
    cd = ZERO_LIFT_DRAG + ATTACHED_DRAG_QUADRATIC * alpha**2 + DRAG_RISE * stall + DRAG_SLOPE * u_smooth
    cm = -sign * MOMENT_DROP * stall
    return np.stack([cl, cd, cm])


def table_rows(step_deg: float = 0.25, limit_deg: float = 45.0, **fit: float) -> NDArray[np.float64]:
    """The shipped table (defaults): columns alpha_deg, cl, cd, cm."""
    alpha = np.arange(-limit_deg, limit_deg + 0.5 * step_deg, step_deg)
    return np.column_stack([alpha, tang_dowell_naca0012_fit(alpha, **fit).T])


def inline_polar(**fit: float) -> dict[str, list[float]]:
    """A variant of the fit as an inline ``airfoil.static_polar`` mapping (for overrides)."""
    rows = table_rows(**fit)
    return {"alpha_deg": rows[:, 0].tolist(), "cl": rows[:, 1].tolist(),
            "cd": rows[:, 2].tolist(), "cm": rows[:, 3].tolist()}


def main(argv: list[str] | None = None) -> None:
    """Write the table as CSV to standard output; ``--stall-angle DEG``, ``--stall-width DEG``
    and ``--lift-drop DL`` vary the fit (the low-Reynolds-number variant of
    ``model_II_low_re_stall.yaml`` is ``--stall-angle 10.21 --stall-width 5``)."""
    import argparse

    parser = argparse.ArgumentParser(prog="python -m blade_sim.polar_fit")
    parser.add_argument("--stall-angle", type=float, default=STALL_ANGLE_DEG, metavar="DEG")
    parser.add_argument("--stall-width", type=float, default=STALL_WIDTH_DEG, metavar="DEG")
    parser.add_argument("--lift-drop", type=float, default=LIFT_DROP, metavar="DL")
    args = parser.parse_args(argv)
    fit = {"stall_angle_deg": args.stall_angle, "stall_width_deg": args.stall_width,
           "lift_drop": args.lift_drop}
    sys.stdout.write("# NACA 0012 static polar, parametric fit of blade_sim.polar_fit (about c/4): "
                     + ", ".join(f"{k} = {v:g}" for k, v in fit.items()) + "\n")
    sys.stdout.write("# alpha_deg,cl,cd,cm\n")
    np.savetxt(sys.stdout, table_rows(**fit), delimiter=",", fmt="%.10g")


if __name__ == "__main__":
    main()
