"""``blade-tunnel bag info|recover|analyze``: bags offline (no ROS needed).

* ``info BAG`` — topics, types, counts, duration and the run metadata.
* ``recover BAG [--output DIR]`` — rebuild a bag whose recorder was killed.
* ``rerun BAG`` — re-simulate the run from the bag alone and compare with the recorded samples:
  "identical", or the first sample that differs (exit status 0, or 1).
* ``analyze BAG [--report FILE.json] [--plot FILE.png] [--window S] [--update-period S]
  [--channels A,B,…] [--reference C] [--modal-method mp|era] [--sample-rate HZ]`` —
  the analyzer's pipeline over the bag (same windows, same numbers as live); report schema in
  msg_docs/offline_report.md.
"""

from __future__ import annotations

import argparse
import json

from blade_tunnel.arguments import bounded_float, new_file

from blade_analysis.offline import analyze_bag, write_report
from blade_analysis.bag import BagError, bag_info, read_measurements, recover

__all__ = ["add_parser"]


def _info(args: argparse.Namespace) -> int:
    info = bag_info(args.bag)
    if args.json:
        print(json.dumps(info, indent=1))
        return 0
    print(f"bag {info['path']}: {info['messages']} messages, {info['duration_s']:.3f} s")
    for topic, t in sorted(info["topics"].items()):
        print(f"  {topic:32s} {t['type']:40s} {t['count']:8d}")
    for key, value in sorted(info["custom_data"].items()):
        first = value.splitlines()[0] if value else ""
        more = " …" if value and len(value.splitlines()) > 1 else ""
        print(f"  {key}: {first}{more}")
    for note in info["notes"]:
        print(f"  note: {note} (counts and times above are the data's)")
    return 0


def _recover(args: argparse.Namespace) -> int:
    summary = recover(args.bag, args.output)
    print(f"recovered {summary['total']} messages into {summary['output']}")
    for topic, n in sorted(summary["messages"].items()):
        print(f"  {topic:32s} {n:8d}")
    for damaged in summary["damaged_chunks"]:
        print(f"  left out: {damaged}")
    return 0


def _sample_rate_of(bag: str) -> float | None:
    """The sample rate of a bag's measurements, from the spacing of its first samples."""
    import itertools

    import numpy as np

    from blade_analysis.bag import iter_measurements

    stamps = [stamp for stamp, _names, _values in itertools.islice(iter_measurements(bag), 200)]
    if len(stamps) < 2:
        return None
    step = float(np.median(np.diff(stamps)))
    return 1.0 / step if step > 0 else None


def _analyze(args: argparse.Namespace) -> int:
    measured = _sample_rate_of(args.bag)
    if args.sample_rate is None:
        args.sample_rate = round(measured, 3) if measured else 1000.0
    elif measured and abs(measured / args.sample_rate - 1.0) > 0.01:
        raise BagError(f"--sample-rate {args.sample_rate:g} Hz, but the bag's samples are "
                       f"{measured:.6g} Hz apart; leave --sample-rate out to use the bag's")
    channels = [c.strip() for c in args.channels.split(",") if c.strip()]
    if not channels:
        raise BagError("--channels: name at least one channel")
    if args.reference is not None and args.reference not in channels:
        raise BagError(f"--reference {args.reference!r} is not among --channels {channels}")
    report = analyze_bag(args.bag, window=args.window, update_period=args.update_period,
                         sample_rate=args.sample_rate, channels=channels,
                         reference=args.reference, modal_method=args.modal_method)
    if args.report:
        write_report(report, args.report)
    last = report["updates"][-1]["channels"] if report["updates"] else {}
    print(f"{args.bag}: {report['received']} samples, {report['missing']} missing, "
          f"{len(report['updates'])} analyzer updates")
    for channel, m in last.items():
        print(f"  {channel:12s} {m['state']:9s} f = {m['dominant_frequency_hz']:>8s} Hz  "
              f"rms = {m['rms']:>12s}  growth = {m['growth_rate_per_s']:>9s} 1/s")
    if args.plot:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        data = read_measurements(args.bag)
        fig, axes = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        for ax, channel in zip(axes, ("root_pitch", "tip_flap")):
            ax.plot(data.stamps, data.channel(channel))
            ax.set_ylabel(channel)
        axes[-1].set_xlabel("time [s]")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=100)
    return 0


def _rerun(args: argparse.Namespace) -> int:
    from blade_tunnel.rerun import rerun_bag

    result = rerun_bag(args.bag)
    print(f"{args.bag}: {result.summary()}")
    return 0 if result.identical else 1


def add_parser(sub: argparse._SubParsersAction) -> None:
    """Register ``bag`` on the ``blade-tunnel`` parser."""
    bag = sub.add_parser("bag", help="rosbag2 bags offline: info, recover, rerun, analyze")
    verbs = bag.add_subparsers(dest="verb", required=True)
    info = verbs.add_parser("info", help="topics, counts, duration, run metadata")
    info.add_argument("bag")
    info.add_argument("--json", action="store_true")
    info.set_defaults(func=_info)
    rec = verbs.add_parser("recover", help="rebuild a bag whose recorder was killed")
    rec.add_argument("bag")
    rec.add_argument("--output")
    rec.set_defaults(func=_recover)
    rer = verbs.add_parser("rerun", help="re-simulate the run from the bag and compare with "
                                         "the recorded samples, bit for bit")
    rer.add_argument("bag")
    rer.set_defaults(func=_rerun)
    ana = verbs.add_parser("analyze", help="the analyzer's pipeline over a bag")
    ana.add_argument("bag")
    ana.add_argument("--report", type=new_file, help="write the JSON report here")
    ana.add_argument("--plot", type=new_file, help="write a time-history PNG here")
    ana.add_argument("--window", type=bounded_float(0.05, 3600.0), default=2.0,
                     help="analysis window [s] (as the analyzer's window parameter)")
    ana.add_argument("--update-period", type=bounded_float(0.01, 3600.0), default=0.5,
                     help="seconds of data between updates")
    ana.add_argument("--sample-rate", type=bounded_float(10.0, 20000.0), default=None,
                     help="the rig's sample rate [Hz] (default: the bag's sample spacing)")
    ana.add_argument("--channels", default="root_pitch,tip_twist,tip_flap,tip_lag",
                     help="comma-separated channels to analyse (as the analyzer's channels)")
    ana.add_argument("--reference", default=None,
                     help="the channel whose growth, spectrum and class decide a point's "
                          "motion (default: tip_twist if analysed, else the first channel)")
    ana.add_argument("--modal-method", choices=("mp", "era"), default="mp",
                     help="free-decay identification: matrix pencil or ERA (a random "
                          "response always uses SSI-cov)")
    ana.set_defaults(func=_analyze)


