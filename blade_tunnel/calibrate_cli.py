"""``blade-tunnel calibrate CALFILE --output DIR``: fit blade parameters to targets and check
held-out ones (:mod:`blade_tunnel.calibrate`; the file: msg_docs/calibration_file.md).

Prints the fitted values with their 90 % intervals and every target's residual; writes
``calibration.json``, ``report.md`` and ``residuals.png``. Exit status 2 for a bad file.
"""

from __future__ import annotations

import argparse

from blade_tunnel.arguments import output_folder

__all__ = ["add_parser"]


def _calibrate(args: argparse.Namespace) -> int:
    from blade_tunnel.calibrate import calibrate, load_calibration, write_report

    spec = load_calibration(args.calfile)
    result = calibrate(spec)
    report = write_report(result, args.output, plots=not args.no_plots)
    data = result.as_dict()
    print(f"calibration {spec.name!r}: cost {result.cost:.4g}, condition {result.condition:.3g}"
          + ("" if result.identifiable else " (not identifiable: the intervals are not "
                                            "confidence intervals)"))
    for p in data["parameters"]:
        lo, hi = p["interval_90"]
        print(f"  {p['name']:40s} {p['initial']:12.6g} -> {p['value']:12.6g}  "
              f"(90 %: {lo:.6g} … {hi:.6g}){'  at a bound' if p['at_bound'] else ''}")
    for kind, rows in (("fit", data["targets"]), ("held out", data["held_out"])):
        for r in rows:
            print(f"  {kind:8s} {r['target']:45s} {r['value']:10.4g} ± {r['sigma']:<6g} "
                  f"model {r['model']:10.4g}  ({r['normalised']:+.2f} σ)")
    print(f"report: {report}")
    return 0


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help="fit blade parameters to targets, check held-out ones")
    p.add_argument("calfile", help="the calibration file (YAML, msg_docs/calibration_file.md)")
    p.add_argument("--output", required=True, type=output_folder, help="folder for the report")
    p.add_argument("--no-plots", action="store_true")
    p.set_defaults(func=_calibrate)
