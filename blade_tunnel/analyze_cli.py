"""``blade-tunnel analyze BLADE ANALYSIS``: the paper's theory analyses from the command line.

Analyses: ``frequencies``, ``statics``, ``flutter``, ``lco`` (describing function), ``sweep``
(nonlinear time integration) and ``forced``. Each prints a table (angles in degrees); ``--json``
prints machine-readable output instead (SI units, radians; keys in msg_docs/analysis_cli.md);
``--plot FILE.png`` writes the matching figure.
"""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from blade_sim.params import BladeModel, load_blade
from blade_sim.structure import StructuralModel
from blade_sim.system import BladeSystem, OperatingPoint

__all__ = ["add_parser"]


def _speeds(text: str) -> np.ndarray:
    """'start:stop:step' (inclusive) or a comma list, in m/s (or Hz)."""
    if ":" in text:
        start, stop, step = (float(x) for x in text.split(":"))
        return np.arange(start, stop + 0.5 * step, step)
    return np.array([float(x) for x in text.split(",")])


def _model(args: argparse.Namespace) -> BladeModel:
    overrides: dict[str, Any] = {}
    if args.modes is not None:
        overrides["discretisation.modes"] = args.modes
    if args.strips is not None:
        overrides["discretisation.strips"] = args.strips
    if getattr(args, "freeplay", None) is not None:
        overrides["root.freeplay_half_width"] = math.radians(args.freeplay)
    return load_blade(args.blade, overrides)


def _emit(args: argparse.Namespace, payload: dict[str, Any], lines: list[str]) -> None:
    if args.json:
        print(json.dumps(payload, indent=2, default=_jsonable))
    else:
        print("\n".join(lines))


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, (np.floating, np.integer, np.bool_)):
        return value.item()
    if isinstance(value, complex):
        return [value.real, value.imag]
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def _frequencies(args: argparse.Namespace) -> None:
    model = _model(args)
    f = StructuralModel(model).natural_frequencies()
    payload = {"analysis": "frequencies", "blade": args.blade, "unit": "Hz",
               "lag": f.lag, "flap": f.flap, "torsion": f.torsion, "coupled": f.coupled}
    lines = [f"{model.name}: in-vacuo natural frequencies [Hz] (gravity "
             f"{'on' if model.environment.gravity else 'off'})"]
    for key in ("flap", "lag", "torsion", "coupled"):
        lines.append(f"  {key:8s}" + "".join(f"{x:9.2f}" for x in payload[key]))
    _emit(args, payload, lines)


def _statics(args: argparse.Namespace) -> None:
    from blade_sim.statics import ConvergenceError, solve_static

    model = _model(args)
    thetas = _speeds(args.theta0_range)
    rows: list[dict[str, Any]] = []
    nan = float("nan")
    for aero in ("linear", "nonlinear"):
        guess = None
        for th in thetas:
            system = BladeSystem(model, OperatingPoint(airspeed=args.airspeed,
                                                       setting_angle=math.radians(th),
                                                       geometric_nonlinearity=args.type == 1,
                                                       stall=aero == "nonlinear"))
            try:
                eq = solve_static(system, guess)
            except ConvergenceError as exc:  # e.g. a fold of the type 1 static branch
                rows.append({"aero": aero, "theta0": math.radians(th), "converged": False,
                             "message": str(exc), "tip_flap": nan, "tip_lag": nan,
                             "tip_elastic_twist": nan, "root_pitch": nan, "iterations": 0})
                guess = None
                continue
            guess = eq.state[: 3 * model.discretisation.modes]
            rows.append({"aero": aero, "theta0": math.radians(th), "converged": True,
                         "message": "", "tip_flap": eq.tip_flap,
                         "tip_lag": eq.tip_lag, "tip_elastic_twist": eq.tip_elastic_twist,
                         "root_pitch": eq.root_pitch, "iterations": eq.iterations})
    lines = [f"static equilibrium, U = {args.airspeed:g} m/s, type {args.type}",
             f"  {'aero':9s} {'theta0':>7s} {'w_t [mm]':>9s} {'v_t [mm]':>9s} "
             f"{'phi_te [deg]':>12s} {'phi_r [deg]':>11s}"]
    for r in rows:
        lines.append(f"  {r['aero']:9s} {math.degrees(r['theta0']):7.2f} {r['tip_flap'] * 1e3:9.3f} "
                     f"{r['tip_lag'] * 1e3:9.3f} {math.degrees(r['tip_elastic_twist']):12.4f} "
                     f"{math.degrees(r['root_pitch']):11.4f}"
                     + ("" if r["converged"] else "  (no convergence)"))
    _emit(args, {"analysis": "statics", "airspeed": args.airspeed, "rows": rows}, lines)
    if args.plot:
        from blade_tunnel.plots import plot_statics

        curves = {aero: [math.degrees(r["tip_elastic_twist"]) for r in rows if r["aero"] == aero]
                  for aero in ("linear", "nonlinear")}
        plot_statics(thetas, curves, args.plot, f"static twist, U = {args.airspeed:g} m/s")


def _flutter(args: argparse.Namespace) -> None:
    from blade_sim.stability import flutter_search

    model = _model(args)
    speeds = _speeds(args.speeds)
    result = flutter_search(model, speeds, setting_angle=math.radians(args.theta0),
                            geometric_nonlinearity=args.type == 1, stall=args.stall)
    payload = {"analysis": "flutter", "flutter_speed": result.flutter_speed,
               "flutter_frequency": result.flutter_frequency,
               "flutter_mode": (result.mode_labels[result.flutter_mode]
                                if result.flutter_mode is not None else None),
               "divergence_speed": result.divergence_speed, "airspeed": result.airspeeds,
               "modes": result.mode_labels, "frequency": result.frequency,
               "damping_ratio": result.damping}
    fs = "none" if result.flutter_speed is None else f"{result.flutter_speed:.3f} m/s"
    ff = "" if result.flutter_frequency is None else f", f_cr = {result.flutter_frequency:.3f} Hz"
    lines = [f"U_cr = {fs}{ff} ({payload['flutter_mode']}); divergence: "
             f"{'none' if result.divergence_speed is None else f'{result.divergence_speed:.3f} m/s'}",
             "  U [m/s] | " + " | ".join(f"{lab:>15s}" for lab in result.mode_labels),
             "          | " + " | ".join(f"{'f [Hz]':>7s} {'zeta':>7s}" for _ in result.mode_labels)]
    for k, U in enumerate(result.airspeeds):
        lines.append(f"  {U:7.2f} | " + " | ".join(
            f"{result.frequency[k, c]:7.2f} {result.damping[k, c]:7.4f}"
            for c in range(len(result.mode_labels))))
    _emit(args, payload, lines)
    if args.plot:
        from blade_tunnel.plots import plot_root_locus, plot_vg_vf

        plot_vg_vf(result, args.plot, f"{model.name}: V-g / V-f")
        plot_root_locus(result, args.plot.replace(".png", "_locus.png"), f"{model.name}: root locus")


def _lco(args: argparse.Namespace) -> None:
    from blade_sim.describing import freeplay_lco

    model = _model(args)
    if model.root.freeplay_half_width <= 0:
        model = model.with_overrides({"root.freeplay_half_width": math.radians(1.5)})
    result = freeplay_lco(model, _speeds(args.speeds), setting_angle=math.radians(args.theta0),
                          geometric_nonlinearity=args.type == 1)
    rows = [{"airspeed": u, "mu": mu, "amplitude": a, "stable": s, "equivalent_stiffness_ratio": r,
             "frequency": f} for u, mu, a, s, r, f in zip(result.airspeed, result.mu,
                                                          result.amplitude, result.stable,
                                                          result.ratio, result.frequency)]
    lines = [f"describing-function LCO, phi_a = {math.degrees(model.root.freeplay_half_width):.3g} deg",
             f"  {'U [m/s]':>8s} {'mu':>7s} {'phi_L [deg]':>11s} {'K_e/K_s':>8s} {'f [Hz]':>7s} branch"]
    for r in rows:
        lines.append(f"  {r['airspeed']:8.2f} {r['mu']:7.3f} {math.degrees(r['amplitude']):11.3f} "
                     f"{r['equivalent_stiffness_ratio']:8.3f} {r['frequency']:7.2f} "
                     f"{'stable' if r['stable'] else 'unstable'}")
    if not rows:
        lines.append("  no LCO at these airspeeds")
    _emit(args, {"analysis": "lco", "half_width": model.root.freeplay_half_width, "rows": rows,
                 "curve1": {"ratio": result.curve.ratio, "speed": result.curve.speed,
                            "kind": result.curve.kind}}, lines)
    if args.plot:
        from blade_tunnel.plots import plot_lco_branches

        plot_lco_branches(result, args.plot)


def _sweep(args: argparse.Namespace) -> None:
    from blade_tunnel.sweeps import lco_sweep, onset_and_divergence

    model = _model(args)
    plucks = [math.radians(float(p)) for p in args.pluck.split(",")]
    points = lco_sweep(model, _speeds(args.speeds), setting_angle=math.radians(args.theta0),
                       geometric_nonlinearity=args.type == 1, stall=not args.attached,
                       initial_root_pitch=plucks, duration=args.duration,
                       settle=min(args.settle, 0.8 * args.duration), channel=args.channel)
    onset, divergence = onset_and_divergence(points)
    rows = [p.__dict__ for p in points]
    lines = [f"nonlinear sweep, theta0 = {args.theta0:g} deg, type {args.type}, channel {args.channel}: "
             f"oscillation onset {onset} m/s, divergence {divergence} m/s",
             f"  {'U [m/s]':>8s} {'pluck':>6s} {'status':>14s} {'LC_u [deg]':>10s} "
             f"{'LC_l [deg]':>10s} {'f [Hz]':>7s}"]
    for p in points:
        lines.append(f"  {p.airspeed:8.2f} {math.degrees(p.initial_root_pitch):6.2f} {p.motion_class:>14s} "
                     f"{math.degrees(p.upper):10.3f} {math.degrees(p.lower):10.3f} {p.frequency:7.2f}")
    _emit(args, {"analysis": "sweep", "onset_speed": onset, "divergence_speed": divergence,
                 "points": rows}, lines)
    if args.plot:
        from blade_tunnel.plots import plot_lco_amplitude

        plot_lco_amplitude({f"theta0 {args.theta0:g} deg type {args.type}": points}, args.plot)


def _forced(args: argparse.Namespace) -> None:
    from blade_tunnel.sweeps import RESPONSE_CHANNELS, forced_response

    model = _model(args)
    amplitude = math.radians(args.amplitude) if args.excitation == "pitch" else args.amplitude
    result = forced_response(model, _speeds(args.frequencies), excitation=args.excitation,
                             amplitude=amplitude, airspeed=args.airspeed,
                             setting_angle=math.radians(args.theta0),
                             geometric_nonlinearity=args.type == 1, method=args.method)
    lines = [f"forced response ({args.excitation}, {args.method}), U = {args.airspeed:g} m/s, "
             f"theta0 = {args.theta0:g} deg, type {args.type}",
             f"  {'f [Hz]':>7s} {'w_t [mm]':>9s} {'v_t [mm]':>9s} {'phi_t [deg]':>11s} note"]
    for i, f in enumerate(result.frequency):
        note = "limit exceeded" if result.exceeded[i] else ("" if result.periodic[i] else "rms (aperiodic)")
        lines.append(f"  {f:7.2f} {result.amplitude['tip_flap'][i] * 1e3:9.3f} "
                     f"{result.amplitude['tip_lag'][i] * 1e3:9.3f} "
                     f"{math.degrees(result.amplitude['tip_twist'][i]):11.4f} {note}")
    payload = {"analysis": "forced", "excitation": args.excitation, "method": args.method,
               "frequency": result.frequency, "periodic": result.periodic,
               "exceeded": result.exceeded,
               "amplitude": {ch: result.amplitude[ch] for ch in RESPONSE_CHANNELS}}
    _emit(args, payload, lines)
    if args.plot:
        from blade_tunnel.plots import plot_forced

        plot_forced({args.method: result}, "tip_flap", args.plot, 1e3, "[mm]")


ANALYSES: dict[str, Callable[[argparse.Namespace], None]] = {
    "frequencies": _frequencies, "statics": _statics, "flutter": _flutter, "lco": _lco,
    "sweep": _sweep, "forced": _forced}


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``analyze`` on the ``blade-tunnel`` parser."""
    p = sub.add_parser("analyze", help="theory analyses: " + ", ".join(ANALYSES),
                       description=__doc__.split("\n\n")[0])
    p.add_argument("blade", help="blade file or shipped model name (model_I, model_II)")
    p.add_argument("analysis", choices=list(ANALYSES))
    p.add_argument("--json", action="store_true", help="machine-readable output (SI, radians)")
    p.add_argument("--plot", help="write the figure to this PNG path")
    p.add_argument("--modes", type=int, help="override N")
    p.add_argument("--strips", type=int, help="override NN")
    p.add_argument("--type", type=int, choices=(0, 1), default=1, help="geometric nonlinearity")
    p.add_argument("--theta0", type=float, default=0.0, help="setting angle [deg]")
    p.add_argument("--airspeed", type=float, default=15.6, help="U for statics/forced [m/s]")
    p.add_argument("--speeds", default="5:35:0.5", help="airspeeds 'start:stop:step' or list [m/s]")
    p.add_argument("--stall", action="store_true", help="flutter: linearise with stall states")
    p.add_argument("--theta0-range", default="0:20:1", help="statics: θ₀ values [deg]")
    p.add_argument("--freeplay", type=float, help="freeplay half-width [deg]")
    p.add_argument("--pluck", default="1.0", help="sweep: initial root pitch(es) [deg]")
    p.add_argument("--duration", type=float, default=4.0, help="sweep/forced: seconds per point")
    p.add_argument("--settle", type=float, default=2.5, help="sweep: transient to discard [s]")
    p.add_argument("--channel", default="tip_twist", help="sweep: channel for LC_u/LC_l")
    p.add_argument("--attached", action="store_true", help="sweep: attached flow only")
    p.add_argument("--excitation", choices=("pitch", "lateral"), default="pitch")
    p.add_argument("--amplitude", type=float, default=1.0,
                   help="forced: theta_c [deg] (pitch) or v_bc [m] (lateral)")
    p.add_argument("--frequencies", default="1:30:0.5", help="forced: 'start:stop:step' [Hz]")
    p.add_argument("--method", choices=("linearized", "time"), default="linearized")
    p.set_defaults(func=lambda args: ANALYSES[args.analysis](args) or 0)
