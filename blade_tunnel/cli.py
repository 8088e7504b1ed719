"""``blade-tunnel``: the command-line entry point.

Subcommands
-----------
``demo``
    A short emulated test of model II without ROS (``./run.sh`` runs a campaign). It prints
    the in-vacuo frequencies, plucks the blade at a ladder of airspeeds (Case A, attached flow)
    and reports the decay or growth at each, then runs the paper's stalled case with freeplay.
``frequencies BLADE``
    Natural frequencies of a blade file (uncoupled per direction, and coupled).
``simulate BLADE``
    One time history written as CSV (SI units, radians), with a one-line summary.
``analyze BLADE ANALYSIS``
    The paper's theory analyses (frequencies, statics, flutter, lco, sweep, forced); see
    :mod:`blade_tunnel.analyze_cli`.
``bag info|recover|rerun|analyze BAG``
    rosbag2 bags offline; see :mod:`blade_tunnel.bag_cli`.
``run CAMPAIGN`` / ``campaigns``
    A tunnel campaign end to end (nodes, bag, report); see :mod:`blade_tunnel.campaign_cli`.
``map MAP`` / ``calibrate CALIBRATION``
    Bifurcation and basin maps on Dask (:mod:`blade_tunnel.map_cli`), and the calibration of a
    blade against test data (:mod:`blade_tunnel.calibrate_cli`).

A user's error (a bad file, a bad request) is one line on stderr and exit status 2
(:data:`blade_tunnel.errors.USER_ERRORS`, caught in :func:`main` only).

Every physical option is SI with angles in degrees on the command line only (converted at once).
"""

from __future__ import annotations

import argparse
import csv
import math
import sys
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from blade_tunnel.arguments import bounded_float, new_file
from blade_tunnel.errors import USER_ERRORS
from blade_sim.errors import SimulationError, shorten
from blade_sim.excitation import Excitation
from blade_sim.integrate import SimulationResult, simulate
from blade_sim.params import load_blade
from blade_sim.structure import StructuralModel
from blade_sim.system import BladeSystem, OperatingPoint
from blade_sim.tunnel import MAX_AIRSPEED

__all__ = ["main"]


def _amplitude_trend(result: SimulationResult, channel: str = "root_pitch") -> tuple[float, float]:
    """(peak-to-peak of the first and of the last 0.3 s) of a channel [same unit]."""
    x = result.channel(channel)
    n = max(1, int(0.3 * result.sample_rate))
    return float(np.ptp(x[1:n + 1])), float(np.ptp(x[-n:]))


def _print_frequencies(model_name: str, model: object) -> None:
    f = StructuralModel(model).natural_frequencies()
    print(f"{model_name}: in-vacuo natural frequencies [Hz]")
    print(f"  flap    {', '.join(f'{x:8.2f}' for x in f.flap)}")
    print(f"  lag     {', '.join(f'{x:8.2f}' for x in f.lag)}")
    print(f"  torsion {', '.join(f'{x:8.2f}' for x in f.torsion)}")
    print(f"  coupled {', '.join(f'{x:8.2f}' for x in f.coupled)}")


def _demo(args: argparse.Namespace) -> int:
    model = load_blade(args.blade)
    print("blade-tunnel demo: Tang & Dowell (1993) model II, emulated tunnel test")
    print(f"blade file: {args.blade}   N = {model.discretisation.modes}, "
          f"NN = {model.discretisation.strips}, rho = {model.environment.air_density} kg/m^3")
    _print_frequencies(model.name, model.with_overrides({"environment.gravity": False}))
    print()
    print("Case A (attached ONERA, linear root), pluck phi_r(0) = 1 deg, theta0 = 0, "
          f"{args.duration:g} s per point:")
    print(f"  {'U [m/s]':>8} {'root pitch p-p first 0.3 s':>27} {'last 0.3 s':>11}  result")
    wall = 0.0
    simulated = 0.0
    for speed in args.speeds:
        system = BladeSystem(model, OperatingPoint(airspeed=speed, stall=False))
        result = simulate(system, args.duration, initial_state=system.pluck_state(math.radians(1)))
        wall += result.wall_time
        simulated += result.time[-1]
        first, last = _amplitude_trend(result)
        verdict = (result.message if result.diverged
                   else "decaying" if last < 0.5 * first else "growing" if last > 1.5 * first
                   else "near neutral")
        print(f"  {speed:8.1f} {math.degrees(first):24.3f} deg {math.degrees(last):7.3f} deg  {verdict}")
    print("  (paper: linear flutter 25.7 m/s theory, 28.51 m/s test; physics.md §9: 25.6 m/s)")
    print()
    freeplay = model.with_overrides({"root.freeplay_half_width": math.radians(1.5)})
    theta0 = math.radians(10.0)
    system = BladeSystem(freeplay, OperatingPoint(airspeed=12.0, setting_angle=theta0))
    result = simulate(system, args.duration, initial_state=system.pluck_state(math.radians(2)))
    wall += result.wall_time
    simulated += result.time[-1]
    tail = slice(-int(0.5 * result.sample_rate), None)
    root = np.degrees(result.channel("root_pitch")[tail])
    flap = result.channel("tip_flap")[tail] * 1e3
    print("Case B (ONERA stall, freeplay phi_a = 1.5 deg), theta0 = 10 deg, U = 12 m/s, "
          "pluck 2 deg:")
    print(f"  {result.message}; {result.freeplay_crossings} freeplay edge crossings")
    print(f"  last 0.5 s: root pitch {root.min():.2f} .. {root.max():.2f} deg, "
          f"tip flap {flap.min():.2f} .. {flap.max():.2f} mm")
    print()
    print(f"simulated {simulated:.1f} s in {wall:.1f} s of wall clock "
          f"({simulated / wall:.2f}x real time)")
    return 0


def _frequencies(args: argparse.Namespace) -> int:
    model = load_blade(args.blade)
    if args.no_gravity:
        model = model.with_overrides({"environment.gravity": False})
    _print_frequencies(args.blade, model)
    return 0


def _simulate(args: argparse.Namespace) -> int:
    overrides = {}
    if args.freeplay is not None:
        overrides["root.freeplay_half_width"] = math.radians(args.freeplay)
    model = load_blade(args.blade, overrides)
    op = OperatingPoint(airspeed=args.airspeed, setting_angle=math.radians(args.theta0),
                        geometric_nonlinearity=args.type == 1, stall=not args.attached)
    pitch = lateral = None
    if (args.cam_amplitude or args.table_amplitude) and args.frequency >= 0.5 * args.sample_rate:
        raise SimulationError(f"--frequency {args.frequency:g} Hz is at or above the Nyquist "
                              f"frequency ({0.5 * args.sample_rate:g} Hz)")
    if args.cam_amplitude:
        from blade_excitation.waveforms import Sine
        pitch = Sine(math.radians(args.cam_amplitude), args.frequency, phase=math.pi / 2)
    if args.table_amplitude:
        from blade_excitation.waveforms import Sine
        lateral = Sine(args.table_amplitude, args.frequency, phase=math.pi / 2)
    system = BladeSystem(model, op, Excitation(pitch=pitch, lateral=lateral))
    y0 = system.pluck_state(math.radians(args.pluck)) if args.pluck else None
    start = time.perf_counter()
    result = simulate(system, args.duration, sample_rate=args.sample_rate, initial_state=y0)
    elapsed = time.perf_counter() - start
    out = sys.stdout if args.output == "-" else Path(args.output).open("w", newline="")
    try:
        writer = csv.writer(out)
        writer.writerow(["time", *result.channels, "cam_pitch", "table_displacement",
                         "table_acceleration"])
        for row in np.column_stack([result.time, result.outputs, result.excitation]):
            writer.writerow([f"{v:.9g}" for v in row])
    finally:
        if out is not sys.stdout:
            out.close()
    print(f"{result.message}; {result.time.size} samples in {elapsed:.2f} s "
          f"({result.realtime_factor:.2f}x real time)", file=sys.stderr)
    return 0


def _parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="blade-tunnel", description=__doc__.split("\n")[0])
    sub = parser.add_subparsers(dest="command", required=True)

    demo = sub.add_parser("demo", help="a short emulated test of model II, without ROS")
    demo.add_argument("--blade", default="model_II", help="blade file or shipped model name")
    demo.add_argument("--duration", type=bounded_float(0.1, 600.0), default=2.0,
                      help="seconds per test point")
    demo.add_argument("--speeds", type=bounded_float(0.0, MAX_AIRSPEED), nargs="+",
                      default=[10.0, 18.0, 24.0, 27.0],
                      help="airspeeds of the pluck ladder [m/s]")
    demo.set_defaults(func=_demo)

    freq = sub.add_parser("frequencies", help="natural frequencies of a blade file")
    freq.add_argument("blade")
    freq.add_argument("--no-gravity", action="store_true")
    freq.set_defaults(func=_frequencies)

    sim = sub.add_parser("simulate", help="one time history as CSV")
    sim.add_argument("blade")
    sim.add_argument("--airspeed", type=bounded_float(0.0, MAX_AIRSPEED), default=15.0,
                     help="U [m/s]")
    sim.add_argument("--theta0", type=bounded_float(-28.0, 28.0), default=0.0,
                     help="setting angle [deg]")
    sim.add_argument("--type", type=int, choices=(0, 1), default=1,
                     help="geometric nonlinearity: 1 on (default), 0 off")
    sim.add_argument("--attached", action="store_true", help="attached flow only (Case A)")
    sim.add_argument("--freeplay", type=bounded_float(0.0, 28.0),
                     help="freeplay half-width [deg]")
    sim.add_argument("--pluck", type=bounded_float(-17.0, 17.0), default=0.0,
                     help="initial root pitch [deg]")
    sim.add_argument("--cam-amplitude", type=bounded_float(-5.0, 5.0), default=0.0,
                     help="theta_c [deg] (the cam's travel: 5 deg)")
    sim.add_argument("--table-amplitude", type=bounded_float(-0.01, 0.01), default=0.0,
                     help="v_bc [m] (the table's travel: 10 mm)")
    sim.add_argument("--frequency", type=bounded_float(0.0, 10000.0, open_low=True),
                     default=5.0, help="excitation frequency [Hz] (below Nyquist)")
    sim.add_argument("--duration", type=bounded_float(0.0, 600.0, open_low=True), default=2.0,
                     help="[s], at most 600 (the samples are held in memory)")
    sim.add_argument("--sample-rate", type=bounded_float(10.0, 20000.0), default=1000.0,
                     help="[Hz]")
    sim.add_argument("--output", default="-", type=lambda t: t if t == "-" else new_file(t),
                     help="CSV file, or - for standard output")
    sim.set_defaults(func=_simulate)

    from blade_tunnel.analyze_cli import add_parser
    from blade_tunnel.calibrate_cli import add_parser as add_calibrate_parser
    from blade_tunnel.map_cli import add_parser as add_map_parser

    add_parser(sub)
    add_map_parser(sub)
    add_calibrate_parser(sub)
    try:  # the bag commands live with the analyzer package (they need rosbags)
        from blade_tunnel.bag_cli import add_parser as add_bag_parser
    except ImportError:  # pragma: no cover
        pass
    else:
        add_bag_parser(sub)
    try:  # the campaign runner needs all three packages
        from blade_tunnel.campaign_cli import add_parser as add_campaign_parser
    except ImportError:  # pragma: no cover
        pass
    else:
        add_campaign_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the exit status."""
    args = _parser().parse_args(argv)
    try:
        return int(args.func(args))
    except USER_ERRORS as exc:       # the one place a user's error becomes a line
        print(f"blade-tunnel: error: {shorten(' '.join(str(exc).split()))}", file=sys.stderr)
        return 2
    except OSError as exc:        # a full disk, an I/O error, a folder gone while writing
        print(f"blade-tunnel: error: {shorten(' '.join(str(exc).split()))}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:     # Ctrl-C in a command without its own handler (e.g. while
        print("blade-tunnel: interrupted", file=sys.stderr)   # the kernels compile)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
