"""``blade-tunnel run CAMPAIGN`` and ``blade-tunnel campaigns``: the campaign command line.

``run`` validates the campaign file (nothing starts if it is malformed: exit status 2 with the
file, line and field), computes the theory reference, runs the tunnel entry
(:func:`blade_tunnel.ros.campaign.run_campaign`), writes the report
(:func:`blade_tunnel.report.build_report`) and prints the summary table. Exit status 0 when the
run completed and the offline re-analysis matches the live one, 1 otherwise.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
from pathlib import Path

from blade_tunnel.arguments import check_output_folder, output_folder
from blade_tunnel.errors import BladeTunnelError
from blade_tunnel.summary import RunStats, RunSummary
from blade_tunnel.campaign import (CampaignError, CampaignInterrupted, campaign_info, load_campaign,
                       point_settings, shipped_campaigns, theory_reference)

__all__ = ["add_parser"]


def add_parser(sub: argparse._SubParsersAction) -> None:
    run = sub.add_parser("run", help="run a tunnel campaign (a campaign YAML or a shipped name)")
    run.add_argument("campaign", help="campaign file, or the name of a shipped campaign "
                                      "(see `blade-tunnel campaigns`)")
    run.add_argument("--output", type=output_folder,
                     help="run folder (default runs/<name>-<time>)")
    pace = run.add_mutually_exclusive_group()
    pace.add_argument("--real-time", action="store_true", help="run at 1x real time")
    pace.add_argument("--fast", type=float, metavar="RATE",
                      help="fast mode at RATE x real time (overrides the campaign's)")
    run.add_argument("--processes", action="store_true",
                     help="run each node as its own process, talking over DDS")
    run.add_argument("--namespace", default="", metavar="NS",
                     help="run every node in this ROS namespace, with the rig's own clock "
                          "(NS/clock): several campaigns side by side in one domain")
    run.add_argument("--discovery-time", type=float, default=None, metavar="SECONDS",
                     help="listen this long to the ROS graph for other nodes on the rig's "
                          "topics before starting (default 4; 0: only during the run)")
    run.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    run.add_argument("--quiet", action="store_true", help="no progress lines")
    run.add_argument("--stall-limit", type=float, default=None, metavar="SECONDS",
                     help="stop the run when it gains no simulated time (or no result) for "
                          "this many wall seconds (default 120); the command then exits 1")
    run.set_defaults(func=_run)
    lst = sub.add_parser("campaigns", help="list the shipped campaigns")
    lst.set_defaults(func=_list)


def _list(args: argparse.Namespace) -> int:
    for path in shipped_campaigns():
        try:
            c = load_campaign(path)
            print(f"{path.stem:32s} {c.name} ({len(c.programme.points)} points, "
                  f"{c.programme.duration:g} s)")
        except CampaignError as exc:
            print(f"{path.stem:32s} INVALID: {exc}")
    return 0


class _Signals:
    """How ``run`` answers SIGINT / SIGTERM, phase by phase (one handler for the whole command,
    so that no moment of it ends in a traceback or a default-action death):

    * before the nodes start (loading, the theory reference): :class:`CampaignInterrupted`;
      there is nothing to report and the command ends at once with one line;
    * while the nodes start and during the run, ``run_campaign`` counts the signals itself and
      turns the first into an orderly stop and a report (``blade_tunnel.ros.campaign``);
    * while the report is written: the first signal is remembered and the report finished
      (it takes seconds), a second one ends the command at once.
    """

    def __init__(self) -> None:
        self.deferred: int | None = None
        self.defer = False
        self.previous: dict[int, object] = {}

    def __enter__(self) -> _Signals:
        import threading

        if threading.current_thread() is threading.main_thread():
            self.previous = {s: signal.signal(s, self._handle)
                             for s in (signal.SIGINT, signal.SIGTERM)}
        return self

    def __exit__(self, *exc: object) -> None:
        for s, old in self.previous.items():
            signal.signal(s, old)

    def _handle(self, signum: int, _frame: object) -> None:
        if self.defer and self.deferred is None:
            self.deferred = signum
            print(f"blade-tunnel: {signal.Signals(signum).name} received; finishing the report "
                  "(again to stop at once)", file=sys.stderr, flush=True)
            return
        raise CampaignInterrupted(signum)


def _run(args: argparse.Namespace) -> int:
    with _Signals() as signals:
        try:
            return _run_command(args, signals)
        except CampaignInterrupted as exc:
            print(f"blade-tunnel: interrupted by {exc} before the run began (nothing to report; "
                  "a bag, if one was opened, is closed)" if not signals.defer else
                  f"blade-tunnel: interrupted by {exc} again; the report is incomplete",
                  file=sys.stderr)
            return 128 + exc.signum


def _run_command(args: argparse.Namespace, signals: _Signals) -> int:
    import dataclasses

    # a bad file or request raises: one line and exit 2 in blade_tunnel.cli.main
    campaign = load_campaign(args.campaign)
    from blade_tunnel.ros.campaign import check_namespace

    namespace = check_namespace(args.namespace)
    if args.real_time:
        campaign = dataclasses.replace(campaign, mode="real_time")
    elif args.fast is not None:
        campaign = dataclasses.replace(campaign, mode="fast", rate_factor=args.fast)
    settings = point_settings(campaign)
    run_dir = args.output or Path("runs") / f"{campaign.slug}-{time.strftime('%Y%m%d-%H%M%S')}"
    check_output_folder(run_dir)        # (the default one too, before anything starts)
    if (run_dir / "bag").exists():
        raise BladeTunnelError(f"{run_dir}/bag exists; choose another --output")
    echo = (lambda _line: None) if args.quiet else (lambda line: print(line, flush=True))
    theory = {}
    if campaign.theory != "none":
        echo(f"theory reference ({campaign.theory}) from the model core …")
        theory = theory_reference(campaign)
        if theory.get("flutter_speed"):
            echo(f"  eigen flutter speed {theory['flutter_speed']:.2f} m/s at "
                 f"{theory['flutter_frequency']:.2f} Hz ({theory.get('critical_mode', '')})")
    from blade_tunnel.report import build_report

    from blade_tunnel.ros.campaign import run_campaign

    from blade_tunnel.ros.campaign import STALL_LIMIT

    stall = STALL_LIMIT if args.stall_limit is None else args.stall_limit
    if not (math.isfinite(stall) and stall > 0):
        raise BladeTunnelError(f"--stall-limit {stall!r} must be a positive number of seconds")
    from blade_tunnel.ros.campaign import DISCOVERY_TIME

    listen = DISCOVERY_TIME if args.discovery_time is None else args.discovery_time
    if not (math.isfinite(listen) and listen >= 0):
        raise BladeTunnelError(f"--discovery-time {listen!r} must be a number of seconds >= 0")
    outcome = run_campaign(campaign, run_dir, processes=args.processes, echo=echo,
                           stall_limit=stall, namespace=namespace, discovery_time=listen)
    signals.defer = True
    aborts = dict(outcome.aborts)
    if outcome.interrupted is not None and outcome.interrupted.get("point") is not None:
        aborts.setdefault(int(outcome.interrupted["point"]),
                          f"interrupted ({outcome.interrupted['signal']})")
    # a stop by the interlock is a flutter search's expected end when its file says so; a
    # watchdog stop, a node that died or a signal never is
    expected_stop = (outcome.stopped_by == "interlock" and campaign.safety.abort_expected)
    echo("writing the report (offline re-analysis of the bag) …")
    run = RunStats(
        mode=outcome.mode, wall_time=outcome.wall_time, simulated_time=outcome.simulated_time,
        real_time_factor=outcome.simulated_time / outcome.wall_time if outcome.wall_time else None,
        sample_rate=campaign.sample_rate, samples_published=outcome.samples_published,
        late_commands=outcome.late_commands,
        stopped_early=outcome.stopped_early or outcome.interrupted is not None,
        stopped_by=outcome.stopped_by, stop_reason=outcome.stop_reason,
        stop_expected=expected_stop, interrupted=outcome.interrupted,
        pace={"requested": campaign.pace, **outcome.pace,
              "held": _pace_held(campaign.pace, outcome.pace)},
        namespace=namespace, watchers=outcome.watchers)
    summary = build_report(run_dir, campaign=campaign_info(campaign), bag=outcome.bag,
                           settings=settings, aborts=aborts, events=outcome.events,
                           run=run, theory=theory, plots=not args.no_plots)
    _print_summary(summary, settings.reference)
    print(f"\nreport: {run_dir / 'report.md'}   summary: {run_dir / 'summary.json'}   "
          f"bag: {outcome.bag}")
    ok = summary.clean
    if not ok:
        print("blade-tunnel: the run is not clean: "
              f"live = offline: {summary.live_vs_offline.identical}, "
              f"samples missing: {summary.run.grid_gaps}", file=sys.stderr)
    if outcome.interrupted is not None:
        print(f"blade-tunnel: interrupted by {outcome.interrupted['signal']}; the report covers "
              "the run up to there", file=sys.stderr)
        return 128 + int(signal.Signals[outcome.interrupted["signal"]])
    late = signals.deferred or (int(signal.Signals[outcome.late_signal])
                                if outcome.late_signal else None)
    if late is not None:
        print(f"blade-tunnel: {signal.Signals(late).name} came after the run had "
              "finished; the report is complete", file=sys.stderr)
        return 128 + late
    if outcome.stopped_early and not expected_stop:
        hint = (" (a flutter search that ends at the boundary says so: safety.abort_expected: "
                "true)" if outcome.stopped_by == "interlock" else "")
        print(f"blade-tunnel: the run stopped before its programme ended: "
              f"{outcome.stop_reason}{hint}", file=sys.stderr)
        return 1
    return 0 if ok else 1


def _pace_held(requested: float, pace: dict) -> bool | None:
    """Whether the simulator held the pace asked for: within 5 % of it on the whole run and
    never more than a second behind (None when unpaced or unknown)."""
    if not requested or "achieved" not in pace:
        return None
    return bool(pace["achieved"] >= 0.95 * requested and pace.get("worst_lag_s", 0.0) <= 1.0)


def _print_summary(summary: RunSummary, reference: str) -> None:
    scale = 180 / math.pi if reference in ("tip_twist", "root_pitch") else 1000.0
    unit = "deg" if reference in ("tip_twist", "root_pitch") else "mm"
    print(f"\n{summary.campaign}")
    print(f"{'#':>3} {'U m/s':>6} {'status':<24} {'motion':<18} {'f Hz':>7} {'zeta':>8} "
          f"{'LC_u ' + unit:>9} {'LC_l ' + unit:>9} {'Z-W V_F':>8}")

    def num(x: float | None, digits: int = 2, s: float = 1.0) -> str:
        return "—" if x is None else f"{x * s:.{digits}f}"

    for r in summary.points:
        crit = r.critical_mode or {}
        print(f"{r.point + 1:>3} {r.airspeed_m_s:>6g} {r.status[:24]:<24} "
              f"{(r.motion or '—')[:18]:<18} "
              f"{num(crit.get('frequency_hz') or r.dominant_frequency_hz):>7} "
              f"{num(crit.get('damping_ratio'), 4):>8} {num(r.lco_upper, 3, scale):>9} "
              f"{num(r.lco_lower, 3, scale):>9} {num(r.zw_speed_m_s):>8}")
    print(f"recorded {summary.run.samples_recorded} samples, {summary.run.grid_gaps} missing; "
          f"live = offline: {'yes' if summary.live_vs_offline.identical else 'NO'}")
