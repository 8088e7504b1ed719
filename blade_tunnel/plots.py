"""PNG plots of the theory results (matplotlib, headless). Imported lazily by the CLI and report.

Each function takes a result object from :mod:`blade_sim.stability`, :mod:`blade_sim.describing`
or :mod:`blade_tunnel.sweeps` and a path, and writes one figure. Angles are shown in degrees.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

from blade_analysis.plots import save_figure
from blade_sim.describing import FreeplayLCO
from blade_sim.stability import FlutterResult
from blade_tunnel.sweeps import ForcedResponse, SweepPoint

__all__ = ["plot_forced", "plot_lco_amplitude", "plot_lco_branches", "plot_map", "plot_psd",
           "plot_root_locus", "plot_statics", "plot_vg_vf"]


_save = save_figure


def plot_vg_vf(result: FlutterResult, path: str | Path, title: str = "") -> Path:
    """V-g (g = 2ζ) and V-f of the tracked modes, with the flutter crossing marked."""
    fig, (ax_g, ax_f) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    for col, label in enumerate(result.mode_labels):
        ax_g.plot(result.airspeeds, 2 * result.damping[:, col], label=label)
        ax_f.plot(result.airspeeds, result.frequency[:, col], label=label)
    ax_g.axhline(0, color="k", lw=0.8)
    if result.flutter_speed is not None:
        for ax in (ax_g, ax_f):
            ax.axvline(result.flutter_speed, color="r", ls="--", lw=0.8)
        ax_f.plot(result.flutter_speed, result.flutter_frequency, "r*", ms=12,
                  label=f"flutter {result.flutter_speed:.2f} m/s, {result.flutter_frequency:.2f} Hz")
    ax_g.set_ylabel("damping g = 2ζ")
    ax_f.set_ylabel("frequency [Hz]")
    ax_f.set_xlabel("airspeed U [m/s]")
    ax_f.set_ylim(0, min(60.0, float(np.nanmax(result.frequency)) * 1.05))
    ax_g.set_ylim(-0.3, max(0.9, float(np.nanmax(2 * result.damping[:, :3])) * 1.05))
    ax_f.legend(fontsize=8)
    ax_g.set_title(title or "V-g and V-f")
    return _save(fig, path)


def plot_root_locus(result: FlutterResult, path: str | Path, title: str = "") -> Path:
    """Tracked eigenvalues in the complex plane, coloured by airspeed."""
    fig, ax = plt.subplots(figsize=(7, 5))
    for col, label in enumerate(result.mode_labels):
        lam = result.eigenvalues[:, col]
        ax.plot(lam.real, lam.imag / (2 * math.pi), "-", lw=0.8)
        sc = ax.scatter(lam.real, lam.imag / (2 * math.pi), c=result.airspeeds, s=10, cmap="viridis")
        ax.annotate(label, (lam.real[0], lam.imag[0] / (2 * math.pi)), fontsize=7)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("Re λ [1/s]")
    ax.set_ylabel("Im λ / 2π [Hz]")
    ax.set_ylim(0, 60)
    fig.colorbar(sc, ax=ax, label="U [m/s]")
    ax.set_title(title or "root locus")
    return _save(fig, path)


def plot_lco_branches(lco: FreeplayLCO, path: str | Path, *,
                      simulated: Sequence[tuple[float, float]] = (), title: str = "") -> Path:
    """μ = φ_L/φ_a against U: stable (solid) and unstable (dashed) branches, as in Fig. 8."""
    fig, ax = plt.subplots(figsize=(7, 5))
    order = np.argsort(lco.airspeed)
    for stable, style, name in ((True, "-", "stable LCO"), (False, "--", "unstable LCO")):
        sel = order[lco.stable[order] == stable]
        if sel.size:
            ax.plot(lco.airspeed[sel], lco.mu[sel], style, color="k", label=name)
    if simulated:
        u, mu = zip(*simulated)
        ax.plot(u, mu, "s", mfc="none", color="tab:blue", label="time integration")
    ax.set_xlabel("airspeed U [m/s]")
    ax.set_ylabel("μ = φ_L / φ_a")
    ax.legend()
    ax.set_title(title or "freeplay LCO, describing function")
    return _save(fig, path)


def plot_lco_amplitude(sweeps: dict[str, Sequence[SweepPoint]], path: str | Path,
                       title: str = "") -> Path:
    """LC_u and LC_l of the tip twist against U for several sweeps (Fig. 3 style)."""
    fig, ax = plt.subplots(figsize=(7, 5))
    for label, points in sweeps.items():
        speeds = [p.airspeed for p in points if p.status != "diverged"]
        upper = [math.degrees(p.upper) for p in points if p.status != "diverged"]
        lower = [math.degrees(p.lower) for p in points if p.status != "diverged"]
        line, = ax.plot(speeds, upper, "-", label=f"{label} LC_u")
        ax.plot(speeds, lower, "--", color=line.get_color(), label=f"{label} LC_l")
        div = [p.airspeed for p in points if p.status == "diverged"]
        if div:
            ax.axvline(div[0], color=line.get_color(), ls=":", lw=1)
    ax.set_xlabel("airspeed U [m/s]")
    ax.set_ylabel("tip twist bounds [deg]")
    ax.legend(fontsize=7)
    ax.set_title(title or "LCO bounds (dotted: divergence)")
    return _save(fig, path)


def plot_statics(theta0_deg: Sequence[float], curves: dict[str, Sequence[float]],
                 path: str | Path, title: str = "") -> Path:
    """Elastic tip twist [deg] against θ₀ [deg] for several (airspeed, aero) curves (Fig. 2)."""
    fig, ax = plt.subplots(figsize=(7, 5))
    for label, twist in curves.items():
        ax.plot(theta0_deg, twist, label=label)
    ax.axvline(13.0, color="k", ls=":", lw=0.8)
    ax.set_xlabel("θ₀ [deg]")
    ax.set_ylabel("elastic tip twist φ_te [deg]")
    ax.legend(fontsize=8)
    ax.set_title(title or "static twist")
    return _save(fig, path)


def plot_forced(responses: dict[str, ForcedResponse], channel: str, path: str | Path,
                scale: float = 1.0, unit: str = "", title: str = "") -> Path:
    """Response amplitude of one channel against excitation frequency (Fig. 4 style)."""
    fig, ax = plt.subplots(figsize=(7, 5))
    for label, resp in responses.items():
        ax.semilogy(resp.frequency, resp.amplitude[channel] * scale, label=label)
        if np.any(resp.exceeded):
            ax.plot(resp.frequency[resp.exceeded], np.full(resp.exceeded.sum(), np.nan), "x")
    ax.set_xlabel("excitation frequency [Hz]")
    ax.set_ylabel(f"{channel} amplitude {unit}")
    ax.legend(fontsize=8)
    ax.set_title(title or f"forced response: {channel}")
    return _save(fig, path)


def plot_psd(frequency: np.ndarray, spectra: dict[str, np.ndarray], path: str | Path,
             title: str = "", xlim: float = 30.0) -> Path:
    """Power spectral densities (semilog)."""
    fig, ax = plt.subplots(figsize=(7, 5))
    for label, psd in spectra.items():
        ax.semilogy(frequency, psd, label=label)
    ax.set_xlim(0, xlim)
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("PSD")
    ax.legend(fontsize=8)
    ax.set_title(title or "PSD")
    return _save(fig, path)


#: Regime colours of the map plots (the sweep statuses).
REGIME_COLOURS = {"static": "#bbbbbb", "lco": "#1f77b4", "quasi-periodic": "#2ca02c",
                  "chaotic": "#d62728", "random": "#9467bd", "indeterminate": "#ff7f0e",
                  "growing": "#8c564b", "diverged": "#000000"}


def plot_map(spec, table, folder: str | Path) -> list[Path]:
    """The plots of a map (:mod:`blade_tunnel.maps`): the bifurcation diagram (section values of
    the measured channel against the first axis), and with two axes or more the regime map
    (status over the first two) and the amplitude map."""
    folder = Path(folder)
    axes = list(spec.axes)
    angle = "twist" in spec.channel or "pitch" in spec.channel
    unit, scale = ("deg", 180.0 / math.pi) if angle else ("mm", 1000.0)
    x_name = axes[0]
    xs = np.array(table.column(x_name).to_pylist(), dtype=float)
    sections = table.column("section").to_pylist()
    status = table.column("status").to_pylist()
    out = []
    fig, ax = plt.subplots(figsize=(7.0, 4.5))
    for regime, colour in REGIME_COLOURS.items():
        px = [x for x, s, sec in zip(xs, status, sections) if s == regime for _ in sec]
        py = [v * scale for s, sec in zip(status, sections) if s == regime for v in sec]
        if px:
            ax.plot(px, py, ".", ms=2.5, color=colour, label=regime)
    ax.set_xlabel(x_name)
    ax.set_ylabel(f"{spec.channel} maxima [{unit}]")
    ax.set_title(f"{spec.name}: bifurcation diagram")
    ax.legend(fontsize=7, markerscale=3)
    out.append(save_figure(fig, folder / "bifurcation.png"))
    if len(axes) >= 2:
        y_name = axes[1]
        xv, yv = np.array(spec.axes[x_name]), np.array(spec.axes[y_name])
        codes = {name: i for i, name in enumerate(REGIME_COLOURS)}
        grid = np.full((yv.size, xv.size), np.nan)
        amp = np.full((yv.size, xv.size), np.nan)
        ys = np.array(table.column(y_name).to_pylist(), dtype=float)
        amplitude = np.array(table.column("amplitude").to_pylist(), dtype=float)
        for x, y, s, a in zip(xs, ys, status, amplitude):
            i, j = int(np.argmin(np.abs(yv - y))), int(np.argmin(np.abs(xv - x)))
            grid[i, j] = codes.get(s, np.nan)
            amp[i, j] = a * scale
        from matplotlib.colors import BoundaryNorm, ListedColormap
        cmap = ListedColormap(list(REGIME_COLOURS.values()))
        norm = BoundaryNorm(np.arange(len(codes) + 1) - 0.5, cmap.N)
        fig, ax = plt.subplots(figsize=(7.0, 4.5))
        ax.pcolormesh(xv, yv, grid, cmap=cmap, norm=norm, shading="nearest")
        present = [name for name in REGIME_COLOURS if name in set(status)]
        handles = [plt.Rectangle((0, 0), 1, 1, color=REGIME_COLOURS[n]) for n in present]
        ax.legend(handles, present, fontsize=7, loc="upper left")
        ax.set_xlabel(x_name)
        ax.set_ylabel(y_name)
        ax.set_title(f"{spec.name}: regime map")
        out.append(save_figure(fig, folder / "regime_map.png"))
        fig, ax = plt.subplots(figsize=(7.0, 4.5))
        mesh = ax.pcolormesh(xv, yv, amp, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label=f"{spec.channel} half peak-to-peak [{unit}]")
        ax.set_xlabel(x_name)
        ax.set_ylabel(y_name)
        ax.set_title(f"{spec.name}: amplitude map")
        out.append(save_figure(fig, folder / "amplitude_map.png"))
    return out


def plot_calibration(report: dict, path: str | Path) -> Path:
    """Normalised residuals (model − target)/σ of the fitted and the held-out targets of a
    calibration (:mod:`blade_tunnel.calibrate`), before the fit's ±1 band."""
    rows = [("fit", r) for r in report["targets"]] + [("held out", r) for r in report["held_out"]]
    fig, ax = plt.subplots(figsize=(7.0, 0.45 * len(rows) + 1.6))
    y = np.arange(len(rows))
    colours = ["#1f77b4" if kind == "fit" else "#d62728" for kind, _ in rows]
    ax.barh(y, [r["normalised"] for _, r in rows], color=colours)
    ax.set_yticks(y, [f"{r['target']} ({kind})" for kind, r in rows], fontsize=7)
    ax.axvspan(-1, 1, color="#dddddd", zorder=0)
    ax.axvline(0, color="k", lw=0.8)
    ax.set_xlabel("(model − target) / σ")
    ax.set_title(f"calibration: {report['calibration']}", fontsize=9)
    return save_figure(fig, path)
