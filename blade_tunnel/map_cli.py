"""``blade-tunnel map MAPFILE --output DIR``: a bifurcation / basin map on Dask
(:mod:`blade_tunnel.maps`; the map file: msg_docs/map_file.md).

Exit status: 0 when every batch is in the table, 1 when some failed (named in
``metadata.json`` and on stderr), 2 for a bad map file or argument.
"""

from __future__ import annotations

import argparse
import sys

from blade_tunnel.arguments import bounded_int, output_folder

__all__ = ["add_parser"]


def _map(args: argparse.Namespace) -> int:
    from blade_tunnel.maps import _progress_printer, load_map, run_map

    spec = load_map(args.mapfile)
    if not args.quiet:
        where = (f"scheduler {args.scheduler}" if args.scheduler else
                 "this process" if args.workers == 0 else
                 f"a local Dask cluster of {args.workers or 'one worker per core'}")
        print(f"map {spec.name!r}: {spec.size} trajectories "
              f"({' x '.join(f'{len(v)} {a}' for a, v in spec.axes.items())}), "
              f"{spec.duration:g} s each, on {where}", file=sys.stderr)
    run = run_map(spec, args.output, workers=args.workers, scheduler=args.scheduler,
                  progress=None if args.quiet else _progress_printer(spec.size),
                  plots=not args.no_plots)
    print(f"{args.output}: {run.trajectories} trajectories in {run.batches} batches "
          f"({run.skipped} already done), {run.wall_time:.1f} s on {run.workers or 'nothing'}; "
          f"results.parquet, metadata.json" + ("" if args.no_plots else ", plots"))
    for failure in run.failed:
        print(f"blade-tunnel: batch {failure['batch']} (trajectories "
              f"{failure['trajectories'][0]}…{failure['trajectories'][-1]}) failed: "
              f"{failure['error']}", file=sys.stderr)
    return 0 if run.complete else 1


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``map`` command."""
    p = sub.add_parser("map", help="a bifurcation / basin map over a grid of settings (Dask)")
    p.add_argument("mapfile", help="the map file (YAML, msg_docs/map_file.md)")
    p.add_argument("--output", required=True, type=output_folder,
                   help="the map's folder (an interrupted map started again resumes there)")
    p.add_argument("--workers", type=bounded_int(0, 4096), default=None,
                   help="local Dask worker processes (default: one per core; 0: run here, "
                        "serially)")
    p.add_argument("--scheduler", default=None,
                   help="address of a running Dask scheduler (tcp://host:8786) instead of a "
                        "local cluster")
    p.add_argument("--no-plots", action="store_true", help="write the table only")
    p.add_argument("--quiet", action="store_true", help="no progress lines")
    p.set_defaults(func=_map)
