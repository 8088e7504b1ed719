"""The run report of a campaign: offline re-analysis of the bag, summary.json, report.md, PNGs.

Pure (no rclpy): everything comes from the bag and plain dictionaries (:func:`build_report`,
called by ``blade-tunnel run`` at the end of a run).

* The bag is read once (:func:`blade_analysis.bag.read_recording`: the samples and the status
  topics), its samples re-analysed offline (:func:`blade_analysis.offline.analyze_offline`, the
  analyzer node's code path) and the result compared key by key with the live
  ``/analysis/points`` and ``/analysis/flutter`` messages recorded in the same bag.
* ``summary.json``: per programme point the airspeed, status (completed or "aborted: …"), motion,
  the least-damped identified mode, the LCO bounds, the motion class, the flutter prediction so
  far; the run statistics (samples, gaps, real-time factor); the theory and paper references.
* ``report.md``: the same as tables, with the plots and a test log.
"""

from __future__ import annotations

import dataclasses
import json
import math
import platform
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from blade_analysis.bag import (Measurements, StatusRecord, bag_info, programme_marks,
                                read_recording)
from blade_analysis.classify import poincare_maxima
from blade_analysis.offline import OfflineAnalysis, analyze_offline
from blade_analysis.points import PointResult, PointSettings
from blade_analysis.spectra import find_peaks_spectrum, power_spectrum
from blade_sim.interface import EVENTS, FLUTTER, POINTS, PROGRAMME_STATUS, STOP_JOINT
from blade_tunnel.summary import LiveVsOffline, PointRow, RunStats, RunSummary

__all__ = ["build_report"]

DEG = 180.0 / math.pi


def _critical_mode(result: PointResult, f_ref: float | None) -> dict[str, Any] | None:
    """The identified mode nearest the theory's critical frequency, else the least damped."""
    modes: list[dict[str, Any]] = [m.as_dict() for m in result.modes]
    if not modes:
        return None
    if f_ref:
        m = min(modes, key=lambda m: abs(m["frequency_hz"] - f_ref))
    else:
        m = min(modes, key=lambda m: m["damping_ratio"])
    return m


def _abort_status(message: str) -> str:
    """The report's short status for a safety event's (or an interrupt's) message."""
    if message.startswith("interrupted"):
        return message
    if "exceeded the limit" in message:
        return "aborted: amplitude limit"
    if "non-finite" in message or "NaN" in message:
        return "aborted: divergence"
    return "aborted: " + message.split(":", 1)[0]


def _fmt(x: float | None, digits: int = 3, scale: float = 1.0) -> str:
    return "—" if x is None or not math.isfinite(x) else f"{x * scale:.{digits}f}"


def build_report(run_dir: str | Path, *, campaign: Mapping[str, Any], bag: str | Path,
                 settings: PointSettings, run: RunStats, aborts: Mapping[int, str] | None = None,
                 events: Sequence[Mapping[str, str]] = (),
                 theory: Mapping[str, Any] | None = None, plots: bool = True) -> RunSummary:
    """Write summary.json, report.md and the PNGs into ``run_dir``; return the summary.

    campaign : name, description, blade, points [{airspeed, dwell, excitation, setting_angle,
        label}], paper {…}.
    run : how the run went (the campaign runner's side; the bag's side is added here).
    aborts : programme point index → the safety event's message.
    theory : optional {"flutter_speed", "flutter_frequency", "speeds", "frequency", "damping",
        "critical": [f per point], "statics": [{channel: value} per point]}.
    """
    run_dir = Path(run_dir)
    aborts = dict(aborts or {})
    theory = dict(theory or {})
    info = bag_info(bag)
    recording = read_recording(bag, (PROGRAMME_STATUS, POINTS, FLUTTER, EVENTS))   # one pass
    data = recording.measurements
    fs = float(run.sample_rate)
    offline = analyze_offline(bag, channels=settings.channels, sample_rate=fs,
                              point_settings=settings, samples=data,
                              marks=programme_marks(recording.statuses[PROGRAMME_STATUS]),
                              skipped=recording.skipped)
    live_points = [r.keys for r in recording.statuses[POINTS]]
    live_flutter = [r.keys for r in recording.statuses[FLUTTER]]
    differing = [i for i, (a, b) in enumerate(zip(offline.points, live_points)) if a != b]
    parity = LiveVsOffline(offline.points == live_points, offline.flutter == live_flutter,
                           len(live_points), len(offline.points), differing)

    grid = np.round(data.stamps * fs).astype(np.int64)
    gaps = int(np.sum(np.diff(grid) - 1)) if grid.size > 1 else 0
    duplicates = int(np.sum(np.diff(grid) == 0)) if grid.size > 1 else 0

    results = offline.results
    by_programme: dict[int, list[int]] = {}
    for k, r in enumerate(results):
        if r.programme_point is not None:
            by_programme.setdefault(int(r.programme_point), []).append(k)
    critical_f = theory.get("critical") or []
    windows = _PointWindows(data, fs, settings.lco_window)

    def peaks(r: PointResult, channel: str) -> list[float]:
        x = windows.tail(r, channel)
        if x is None or x.size < 64 or np.std(x) == 0:
            return []
        f, p = power_spectrum(x, fs, settings.spectrum)
        return [round(pk.frequency, 3) for pk in
                sorted(find_peaks_spectrum(f, p, count=4, min_ratio=1e-3, fmin=0.5),
                       key=lambda pk: -pk.density)]

    stopped = _stop_time(recording.statuses[EVENTS], campaign["points"], fs)
    if stopped is None and run.stopped_by in ("watchdog", "node exit") and data.stamps.size:
        stopped = float(data.stamps[-1])      # the rig stood still or died: its last sample
    rows = []
    for i, point in enumerate(campaign["points"]):
        ks = by_programme.get(i, [])
        status = (_abort_status(aborts[i]) if i in aborts
                  else "completed" if ks else "not reached" if i > max(aborts, default=i)
                  else "no data")
        start = point.get("start")
        if stopped is not None and start is not None:
            if status in ("completed", "no data") and start <= stopped < start + point["dwell"]:
                # the run stopped (a signal, the watchdog) during this point's dwell
                status = f"cut at {stopped - start:.2f} s of its {point['dwell']:g} s dwell"
            elif status == "no data" and start > stopped:
                status = "not reached"
        if status == "completed" and results[ks[-1]].missing_samples:
            status = f"incomplete: {results[ks[-1]].missing_samples} samples missing"
        row = PointRow(i, point.get("label", ""), point["airspeed"],
                       point.get("setting_angle_deg"), point["excitation"], status, None)
        if ks:
            k = ks[-1]
            r = results[k]
            pred = offline.summaries[k]
            zw = pred.prediction("Zimmerman-Weissenburger")
            ref = settings.reference
            bounds = r.lco.bounds.get(ref) if r.lco is not None else None
            classification = r.classification.as_dict() if r.classification is not None else {}
            damping = theory.get("critical_damping") or []
            row = PointRow(
                i, point.get("label", ""), point["airspeed"], point.get("setting_angle_deg"),
                point["excitation"], status, r.motion, analysed=True,
                dominant_frequency_hz=r.dominant_frequency,
                critical_mode=_critical_mode(r, critical_f[i] if i < len(critical_f) else None),
                lco_upper=None if bounds is None else bounds.upper,
                lco_lower=None if bounds is None else bounds.lower,
                classification=classification.get("label"), period=classification.get("period"),
                means=r.means, forced=r.forced.as_dict() if r.forced is not None else None,
                theory_frequency_hz=critical_f[i] if i < len(critical_f) else None,
                theory_damping=damping[i] if i < len(damping) else None,
                abort_message=aborts.get(i), zw_speed_m_s=zw.speed, zw_confidence=zw.confidence,
                damping_speed_m_s=pred.prediction("damping extrapolation").speed,
                envelope_speed_m_s=pred.prediction("envelope function").speed,
                alarm="; ".join(pred.alarm),
                psd_peaks_hz={c: peaks(r, c) for c in dict.fromkeys([ref, "tip_flap"])},
                analysis_keys=offline.points[k])
        rows.append(row)
    run = dataclasses.replace(run, samples_recorded=int(data.stamps.size), grid_gaps=gaps,
                              duplicates=duplicates, bag_messages=info["messages"],
                              bag_topics={t: v["count"] for t, v in info["topics"].items()})
    summary = RunSummary(
        campaign.get("name"), campaign.get("description", ""), campaign.get("blade"),
        platform.machine(), run, rows,
        flutter_prediction=dict(offline.flutter[-1]) if offline.flutter else {},
        live_vs_offline=parity,
        theory={k: v for k, v in theory.items() if k not in ("frequency", "damping", "speeds")},
        paper=dict(campaign.get("paper") or {}), events=[dict(e) for e in events])
    figures: list[tuple[str, str]] = []
    if plots:
        figures = _plots(run_dir, campaign, data, offline, settings, theory, windows)
    (run_dir / "summary.json").write_text(
        json.dumps(summary.as_json(), indent=1, default=_jsonable) + "\n", encoding="utf-8")
    (run_dir / "report.md").write_text(_markdown(summary, figures, settings), encoding="utf-8")
    return summary


def _stop_time(events: Sequence[StatusRecord], points: Sequence[Mapping[str, Any]], fs: float
               ) -> float | None:
    """When a ``rig_stop`` took effect [s] if that was before the programme's end (the
    programme's own stop comes at its end): the run was stopped early, by a signal or the
    runner's watchdog; from the rig's command log in the bag (``/blade/events``)."""
    if not points or points[-1].get("start") is None:
        return None
    end = points[-1]["start"] + points[-1]["dwell"]
    applied = []
    for keys in (e.keys for e in events):
        if keys.get("command") == STOP_JOINT:
            try:
                applied.append(int(keys["applied_ns"]) * 1e-9)
            except (KeyError, ValueError):
                continue
    first = min(applied, default=None)
    return first if first is not None and first < end - 0.5 / fs else None


def _jsonable(x: Any) -> Any:
    if isinstance(x, (np.floating, np.integer)):
        return x.item()
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, complex):
        return [x.real, x.imag]
    return str(x)


class _PointWindows:
    """The samples of an analysed point (from its start stamp and duration) in the run's data,
    whole or its last ``lco_window`` seconds (the part the point analysis used)."""

    def __init__(self, data: Measurements, sample_rate: float, lco_window: float) -> None:
        self.data, self.fs = data, sample_rate
        self.last = int(lco_window * sample_rate)
        self.index = {round(float(s), 9): i for i, s in enumerate(data.stamps)}

    def whole(self, r: PointResult, channel: str) -> np.ndarray | None:
        i0 = self.index.get(round(r.start, 9))
        if i0 is None or channel not in self.data.channels:
            return None
        return self.data.channel(channel)[i0:i0 + int(round(r.duration * self.fs)) + 1]

    def tail(self, r: PointResult, channel: str) -> np.ndarray | None:
        x = self.whole(r, channel)
        return None if x is None else x[-min(x.size, self.last):]


def _plots(run_dir: Path, campaign: Mapping[str, Any], data: Measurements,
           offline: OfflineAnalysis, settings: PointSettings, theory: Mapping[str, Any],
           windows: _PointWindows) -> list[tuple[str, str]]:
    from blade_analysis import plots

    figures = []
    ref = settings.reference
    t = data.stamps
    step = max(1, t.size // 20000)
    channels = {c: data.channel(c)[::step] for c in (ref, "tip_flap", "airspeed")
                if c in data.channels}
    results = offline.results
    marks = [r.start for r in results]
    figures.append(("time history", plots.plot_time_history(
        t[::step], channels, run_dir / "time_history.png", markers=marks,
        title=f"{campaign.get('name')}: the whole run").name))
    monitor = offline.monitor
    if monitor.modal_points:
        th = None
        if theory.get("speeds") is not None:
            th = (np.asarray(theory["speeds"]), np.asarray(theory["frequency"]),
                  np.asarray(theory["damping"]))
        final = offline.summaries[-1]
        preds = {"Z-W": final.prediction("Zimmerman-Weissenburger").speed,
                 "damping": final.prediction("damping extrapolation").speed,
                 "envelope": final.prediction("envelope function").speed}
        figures.append(("V-g / V-f", plots.plot_vg_vf_measured(
            monitor.tracks(), run_dir / "vg_vf.png", theory=th, predictions=preds,
            title="identified modes (markers ±1σ), theory (grey)").name))
    # per-point figures for the steady / forced points, the PSD of every point's window
    names = [c for c in settings.channels if c in data.channels]
    bif = []
    for r in results:
        window = {c: x for c in names if (x := windows.whole(r, c)) is not None}
        x = window.get(ref)
        if x is None or x.size < 64:
            continue
        tail = windows.tail(r, ref)
        assert tail is not None     # the whole window is there (x above)
        sec = poincare_maxima(tail, windows.fs, min_distance=0.5 / r.dominant_frequency
                              if r.dominant_frequency > 0 else 0.0)[:, 1]
        bif.append((r.airspeed, sec))
        if r.motion in ("decaying", "quiet") and len(results) > 3:
            continue
        tag = f"point{r.index:02d}"
        figures.append((f"PSD, U = {r.airspeed:g} m/s ({r.motion})",
                        plots.plot_psd_peaks({c: window[c][-tail.size:] for c in names[:3]
                                              if c in window},
                                             windows.fs, run_dir / f"{tag}_psd.png",
                                             title=f"U = {r.airspeed:g} m/s").name))
        if r.motion not in ("decaying", "quiet"):
            other = "tip_flap" if ref != "tip_flap" and "tip_flap" in window else None
            figures.append((f"phase plane, U = {r.airspeed:g} m/s", plots.plot_phase_plane(
                tail, windows.fs, run_dir / f"{tag}_phase.png", channel=ref,
                other=None if other is None else window[other][-tail.size:],
                other_channel=other or "", title=f"U = {r.airspeed:g} m/s").name))
            figures.append((f"Poincaré section, U = {r.airspeed:g} m/s",
                            plots.plot_poincare(sec, run_dir / f"{tag}_poincare.png",
                                                channel=ref).name))
    if len(bif) > 1:
        figures.append(("bifurcation diagram", plots.plot_bifurcation(
            bif, run_dir / "bifurcation.png", channel=ref,
            title="peaks of the last window of each point").name))
    if ref in data.channels and t.size > 2000:
        figures.append(("spectrogram", plots.plot_spectrogram(
            data.channel(ref), windows.fs, run_dir / "spectrogram.png", channel=ref).name))
    return figures


def _markdown(summary: RunSummary, figures: Sequence[tuple[str, str]],
              settings: PointSettings) -> str:
    run = summary.run
    ref = settings.reference
    scale = DEG if ref in ("tip_twist", "root_pitch", "tip_elastic_twist") else 1000.0
    unit = "deg" if scale == DEG else "mm"
    lines = [f"# {summary.campaign}", ""]
    if summary.description:
        lines += [summary.description, ""]
    lines += [
        f"Blade: `{summary.blade}`. Run: {run.mode}, "
        f"{_fmt(run.simulated_time, 1)} s simulated in {_fmt(run.wall_time, 1)} s "
        f"of wall time (real-time factor {_fmt(run.real_time_factor, 2)}), "
        f"{run.sample_rate:g} Hz.",
        "",
    ]
    pace = run.pace or {}
    if pace.get("requested"):
        held = pace.get("held")
        lines += [f"Pace: asked {pace['requested']:g}× real time, held "
                  f"{_fmt(pace.get('achieved'), 2)}× by the simulator, at worst "
                  f"{_fmt(pace.get('worst_lag_s'), 2)} s of simulated time behind it"
                  + ("" if held is None else " (held)" if held else " (**not held**)")
                  + ("" if run.late_commands is None
                     else f"; {run.late_commands} late commands") + ".", ""]
    if run.namespace:
        lines += [f"ROS namespace: `{run.namespace}` (the rig's clock: `{run.namespace}/clock`).",
                  ""]
    if run.watchers:
        lines += ["Other nodes listened to the rig (harmless): "
                  + "; ".join(run.watchers) + ".", ""]
    if run.stop_reason and not run.interrupted:
        lines += [f"**Stopped early** ({run.stopped_by}): {run.stop_reason}"
                  + (" — this campaign's expected end." if run.stop_expected else "."),
                  ""]
    stop = run.interrupted
    if stop:
        point = stop.get("point")
        lines += [f"**Interrupted** by {stop.get('signal')} at point "
                  f"{'—' if point is None else point + 1} (t = {_fmt(stop.get('time'), 2)} s): "
                  "the excitation was stopped and the tunnel ramped down; the report covers the "
                  "run up to there.", ""]
    lines += [
        "## Test points",
        "",
        f"Reference channel `{ref}`. Modes: the identified mode nearest the theory's critical "
        "mode (else the least damped); prediction: Zimmerman–Weissenburger after this point.",
        "",
        f"| # | U [m/s] | excitation | status | motion | f [Hz] | mode f [Hz] | ζ | "
        f"theory f, ζ | LC_u [{unit}] | LC_l [{unit}] | class | Z-W V_F [m/s] |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in summary.points:
        crit = r.critical_mode or {}
        cls = r.classification or "—"
        if cls == "periodic" and r.period:
            cls = f"period-{r.period}"
        lines.append(
            f"| {r.point + 1} | {r.airspeed_m_s:g} | {r.excitation} | {r.status} | "
            f"{r.motion or '—'} | {_fmt(r.dominant_frequency_hz, 2)} | "
            f"{_fmt(crit.get('frequency_hz'), 2)} | {_fmt(crit.get('damping_ratio'), 4)} | "
            + (f"{_fmt(r.theory_frequency_hz, 2)}, {_fmt(r.theory_damping, 4)} | "
               if r.theory_frequency_hz is not None else "— | ")
            + f"{_fmt(r.lco_upper, 3, scale)} | {_fmt(r.lco_lower, 3, scale)} | "
            f"{cls} | {_fmt(r.zw_speed_m_s, 2)} |")
    pred = summary.flutter_prediction
    if pred:
        lines += ["", "## Flutter-speed prediction (after the last point)", "",
                  "| method | V_F [m/s] | ± [m/s] | confidence | note |", "|---|---|---|---|---|"]
        for slug, name in (("damping", "damping extrapolation"),
                           ("zw", "Zimmerman–Weissenburger"), ("envelope", "envelope function")):
            lines.append(f"| {name} | {pred.get(f'{slug}.speed_m_s') or '—'} | "
                         f"{pred.get(f'{slug}.speed_std_m_s') or '—'} | "
                         f"{pred.get(f'{slug}.confidence', '—')} | {pred.get(f'{slug}.message', '')} |")
        if pred.get("alarm"):
            lines += ["", f"**Alarm:** {pred['alarm']}"]
    comparison = _comparison(summary)
    if comparison:
        lines += ["", "## Against the paper and the theory", "",
                  "| quantity | this run | theory (this model) | paper, theory | paper, test |",
                  "|---|---|---|---|---|"] + comparison
    statics = [r for r in summary.points if r.means]
    theory_statics = summary.theory.get("statics")
    if theory_statics:
        lines += ["", "## Static deflections (mean over the end of each point)", "",
                  "| # | U [m/s] | θ₀ [deg] | w_t [mm] | theory | v_t [mm] | theory | "
                  "φ_te [deg] | theory |", "|---|---|---|---|---|---|---|---|---|"]
        for r in statics:
            th = theory_statics[r.point] if r.point < len(theory_statics) else {}
            m = r.means
            lines.append(
                f"| {r.point + 1} | {r.airspeed_m_s:g} | {_fmt(r.setting_angle_deg, 1)} | "
                f"{_fmt(m.get('tip_flap'), 2, 1000)} | {_fmt(th.get('tip_flap'), 2, 1000)} | "
                f"{_fmt(m.get('tip_lag'), 2, 1000)} | {_fmt(th.get('tip_lag'), 2, 1000)} | "
                f"{_fmt(m.get('tip_elastic_twist'), 3, DEG)} | "
                f"{_fmt(th.get('tip_elastic_twist'), 3, DEG)} |")
    par = summary.live_vs_offline
    lines += [
        "", "## Live against offline", "",
        f"The bag was re-analysed offline with the analyzer's code. Points: "
        f"{par.points_offline} offline, {par.points_live} live; "
        + ("**every key of every point and of every flutter prediction is identical.**"
           if par.identical
           else f"**they differ** (points identical: {par.points_identical}, predictions "
                f"identical: {par.flutter_identical}, differing points: "
                f"{par.differing_points})."),
        "", "## Recording", "",
        f"{run.samples_recorded} measurement samples recorded"
        + (f" of {run.samples_published} published" if run.samples_published else "")
        + f"; {run.grid_gaps} gaps and {run.duplicates} duplicates in the sample grid; "
        f"{run.bag_messages} messages in the bag (`bag/`)."
        + ("" if run.late_commands is None else
           f" Commands applied after their stamp (late): {run.late_commands}.")
        + " `blade-tunnel bag rerun bag` re-simulates the run from the bag and compares it.", "",
        "| topic | messages |", "|---|---|"]
    lines += [f"| `{t}` | {n} |" for t, n in sorted(run.bag_topics.items())]
    if summary.events:
        lines += ["", "## Test log: safety events", ""]
        for e in summary.events:
            point = e.get("point", "")
            lines.append(f"* t = {e.get('time', '?')} s, point "
                         f"{int(point) + 1 if point else '?'}: {e.get('message', '')} "
                         f"({e.get('action', '')})")
    if figures:
        lines += ["", "## Plots", ""]
        for title, name in figures:
            lines += [f"**{title}**", "", f"![{title}]({name})", ""]
    return "\n".join(lines) + "\n"


def _comparison(summary: RunSummary) -> list[str]:
    paper = summary.paper
    theory = summary.theory
    pred = summary.flutter_prediction
    rows = []
    if "theory_flutter_speed" in paper or theory.get("flutter_speed"):
        zw = pred.get("zw.speed_m_s") or "—"
        aborted = [r.airspeed_m_s for r in summary.points
                   if str(r.status).startswith("aborted")]
        rows.append(f"| flutter speed [m/s] | Z-W {zw}; first abort at "
                    f"{aborted[0] if aborted else '—'} | {_fmt(theory.get('flutter_speed'), 2)} | "
                    f"{paper.get('theory_flutter_speed', '—')} | {paper.get('test_flutter_speed', '—')} |")
    if "theory_flutter_frequency" in paper or theory.get("flutter_frequency"):
        growing = [r for r in summary.points if r.motion == "growing"]
        ours = (f"{growing[0].dominant_frequency_hz:.2f} (growth at "
                f"{growing[0].airspeed_m_s:g} m/s)" if growing else "—")
        rows.append(f"| flutter frequency [Hz] | {ours} | {_fmt(theory.get('flutter_frequency'), 2)} | "
                    f"{paper.get('theory_flutter_frequency', '—')} | "
                    f"{paper.get('test_flutter_frequency', '—')} |")
    for key, value in paper.items():
        if key.startswith(("theory_flutter", "test_flutter")):
            continue
        if isinstance(value, Mapping):
            ours = value.get("ours")
            ours_text = _ours(summary, ours) if ours else "—"
            rows.append(f"| {value.get('quantity', key)} | {ours_text} | — | "
                        f"{value.get('theory', '—')} | {value.get('test', '—')} |")
    return rows


def _ours(summary: RunSummary, rule: str) -> str:
    """A this-run value for the comparison table: 'lco_onset', 'lco_frequency', 'psd_peaks'."""
    points = [r for r in summary.points if r.motion]
    if rule == "lco_onset":   # the lowest airspeed whose motion is sustained (not dying out)
        lco = [r.airspeed_m_s for r in points if r.motion not in ("decaying", "quiet")]
        if not lco:
            return "no LCO"
        first = min(lco)
        kind = next(r.motion for r in points if r.airspeed_m_s == first)
        return f"{first:g} m/s ({kind})"
    if rule == "lco_frequency":
        f = [r.dominant_frequency_hz for r in points if str(r.motion).startswith("lco")]
        return ", ".join(f"{x:.2f} Hz" for x in f) or "—"
    if rule == "motions":
        return "; ".join(f"{r.airspeed_m_s:g} m/s: {r.motion}" for r in points)
    if rule.startswith("psd_peaks"):
        channel = rule.partition(":")[2] or None
        out = []
        for r in points:
            peaks = r.psd_peaks_hz
            values: list[float] | None = peaks.get(channel) if channel else next(iter(peaks.values()), [])
            out.append(", ".join(f"{f:.2f}" for f in (values or [])) + " Hz")
        return "; ".join(out) or "—"
    return "—"
