"""PNG plots of measured data and analysis results (matplotlib, headless; imported lazily).

* :func:`plot_vg_vf_measured` — identified V-g and V-f per mode track with ±1σ error bars, the
  eigen (theory) curves optionally underneath, and the predicted flutter speeds;
* :func:`plot_psd_peaks` — Welch PSD of channels with the peaks marked;
* :func:`plot_phase_plane` — x against ẋ (Savitzky–Golay derivative) and flap against twist;
* :func:`plot_poincare` — a Poincaré section as a return map p[k+1] against p[k];
* :func:`plot_bifurcation` — section (peak) values against airspeed, one column per point;
* :func:`plot_spectrogram` — scipy.signal.spectrogram of one channel;
* :func:`plot_time_history` — channels against time.

Angles are shown in degrees when the channel unit is rad (names from the measurement topic).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from scipy import signal as sps

from .spectra import SpectrumSettings, find_peaks_spectrum, power_spectrum
from .tracking import Track

__all__ = ["plot_vg_vf_measured", "plot_psd_peaks", "plot_phase_plane", "plot_poincare",
           "plot_bifurcation", "plot_spectrogram", "plot_time_history", "display_scale",
           "save_figure"]

ANGLE_CHANNELS = ("tip_twist", "root_pitch", "tip_elastic_twist", "cam_pitch")


def save_figure(fig: plt.Figure, path: str | Path) -> Path:
    """Write ``fig`` as a PNG (110 dpi, tight layout), creating the folder; close it (every
    plot of the project, blade_tunnel.plots too)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path


_save = save_figure

def display_scale(channel: str) -> tuple[float, str]:
    """(factor, unit) for showing a channel: degrees for angles, mm for deflections."""
    if channel in ANGLE_CHANNELS:
        return math.degrees(1.0), "deg"
    if channel in ("tip_flap", "tip_lag"):
        return 1000.0, "mm"
    return 1.0, ""


def plot_vg_vf_measured(tracks: Sequence[Track], path: str | Path, *,
                        theory: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
                        predictions: Mapping[str, float | None] | None = None,
                        title: str = "") -> Path:
    """V-g (g = 2ζ) and V-f of identified mode tracks (markers, ±1σ); ``theory`` = (U, f, ζ)
    arrays (S,), (S, M), (S, M) drawn as lines; predicted flutter speeds as vertical lines."""
    fig, (ax_g, ax_f) = plt.subplots(2, 1, figsize=(7, 7), sharex=True)
    measured_f = [f for t in tracks for f in t.frequency] or [1.0]
    measured_g = [2 * z for t in tracks for z in t.damping] or [0.0]
    f_top = 1.4 * max(measured_f)
    if theory is not None:
        u, f, z = theory
        for col in range(f.shape[1]):
            if np.min(f[:, col]) > f_top:
                continue                      # modes above the identified band
            ax_g.plot(u, 2 * z[:, col], color="0.75", lw=1, zorder=1)
            ax_f.plot(u, f[:, col], color="0.75", lw=1, zorder=1)
    g_lo, g_hi = min(measured_g), max(measured_g)
    pad = 0.25 * max(g_hi - g_lo, 0.05)
    ax_g.set_ylim(min(g_lo - pad, -pad), g_hi + pad)
    ax_f.set_ylim(0.0, f_top)
    for t in tracks:
        if len(t.speeds) < 2:
            continue
        ax_g.errorbar(t.speeds, 2 * t.damping, yerr=2 * t.damping_std, marker="o", capsize=3,
                      label=f"track {t.index}")
        ax_f.errorbar(t.speeds, t.frequency, yerr=t.frequency_std, marker="o", capsize=3)
    for name, speed in (predictions or {}).items():
        if speed is not None and math.isfinite(speed):
            for ax in (ax_g, ax_f):
                ax.axvline(speed, ls="--", lw=1)
            ax_g.annotate(f"{name} {speed:.2f}", (speed, 0), rotation=90, va="bottom",
                          fontsize=8)
    ax_g.axhline(0.0, color="k", lw=0.8)
    ax_g.set_ylabel("damping g = 2ζ")
    ax_f.set_ylabel("frequency [Hz]")
    ax_f.set_xlabel("airspeed U [m/s]")
    ax_g.legend(fontsize=8)
    ax_g.set_title(title or "identified V-g / V-f (grey: theory)")
    return _save(fig, path)


def plot_psd_peaks(channels: Mapping[str, np.ndarray], sample_rate: float, path: str | Path, *,
                   settings: SpectrumSettings = SpectrumSettings(), fmax: float = 100.0,
                   peaks: int = 4, title: str = "") -> Path:
    """Welch PSD (log scale) of each channel, its strongest peaks labelled in Hz."""
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, x in channels.items():
        scale, unit = display_scale(name)
        f, p = power_spectrum(np.asarray(x) * scale, sample_rate, settings)
        sel = f <= fmax
        line, = ax.semilogy(f[sel], p[sel], lw=1, label=f"{name} [{unit}²/Hz]" if unit else name)
        for pk in find_peaks_spectrum(f[sel], p[sel], count=peaks, min_ratio=1e-3, fmin=0.2):
            ax.plot(pk.frequency, pk.density, "v", color=line.get_color())
            ax.annotate(f"{pk.frequency:.2f}", (pk.frequency, pk.density), fontsize=7,
                        xytext=(2, 4), textcoords="offset points")
    ax.set_xlabel("frequency [Hz]")
    ax.set_ylabel("PSD")
    ax.legend(fontsize=8)
    ax.set_title(title)
    return _save(fig, path)


def plot_phase_plane(x: np.ndarray, sample_rate: float, path: str | Path, *, channel: str = "",
                     other: np.ndarray | None = None, other_channel: str = "",
                     title: str = "") -> Path:
    """x against ẋ (Savitzky–Golay, 11 points, cubic) and, if given, x against ``other``."""
    sx, ux = display_scale(channel)
    xs = np.asarray(x) * sx
    rate = sps.savgol_filter(xs, 11, 3, deriv=1, delta=1.0 / sample_rate) if xs.size > 11 \
        else np.gradient(xs) * sample_rate
    panels = 2 if other is not None else 1
    fig, axes = plt.subplots(1, panels, figsize=(5 * panels, 4.5), squeeze=False)
    ax = axes[0, 0]
    ax.plot(xs, rate, lw=0.6)
    ax.set_xlabel(f"{channel} [{ux}]")
    ax.set_ylabel(f"d{channel}/dt [{ux}/s]")
    if other is not None:
        so, uo = display_scale(other_channel)
        ax2 = axes[0, 1]
        ax2.plot(np.asarray(other) * so, xs, lw=0.6)
        ax2.set_xlabel(f"{other_channel} [{uo}]")
        ax2.set_ylabel(f"{channel} [{ux}]")
    fig.suptitle(title)
    return _save(fig, path)


def plot_poincare(section: np.ndarray, path: str | Path, *, channel: str = "",
                  title: str = "") -> Path:
    """Return map p[k+1] against p[k] of a Poincaré section."""
    s, unit = display_scale(channel)
    p = np.asarray(section) * s
    fig, ax = plt.subplots(figsize=(5, 5))
    if p.size > 1:
        ax.plot(p[:-1], p[1:], ".", ms=3)
    ax.set_xlabel(f"p[k] {channel} [{unit}]")
    ax.set_ylabel(f"p[k+1] [{unit}]")
    ax.set_title(title or "Poincaré section (return map)")
    return _save(fig, path)


def plot_bifurcation(points: Sequence[tuple[float, np.ndarray]], path: str | Path, *,
                     channel: str = "", title: str = "") -> Path:
    """Section values (e.g. successive maxima) against airspeed: one column per test point."""
    s, unit = display_scale(channel)
    fig, ax = plt.subplots(figsize=(7, 4))
    for u, values in points:
        v = np.asarray(values) * s
        ax.plot(np.full(v.size, u), v, ".", color="k", ms=2)
    ax.set_xlabel("airspeed U [m/s]")
    ax.set_ylabel(f"{channel} peaks [{unit}]")
    ax.set_title(title or "bifurcation diagram")
    return _save(fig, path)


def plot_spectrogram(x: np.ndarray, sample_rate: float, path: str | Path, *, channel: str = "",
                     fmax: float = 60.0, segment: float = 1.0, title: str = "") -> Path:
    """Spectrogram (Hann, 75 % overlap) of one channel, in dB."""
    s, unit = display_scale(channel)
    n = max(16, int(segment * sample_rate))
    f, t, sxx = sps.spectrogram(np.asarray(x) * s, fs=sample_rate, nperseg=n,
                                noverlap=3 * n // 4)
    sel = f <= fmax
    fig, ax = plt.subplots(figsize=(7, 4))
    mesh = ax.pcolormesh(t, f[sel], 10 * np.log10(np.maximum(sxx[sel], 1e-300)), shading="auto")
    fig.colorbar(mesh, ax=ax, label=f"dB re 1 {unit}²/Hz" if unit else "dB")
    ax.set_xlabel("time [s]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title(title or f"spectrogram of {channel}")
    return _save(fig, path)


def plot_time_history(time: np.ndarray, channels: Mapping[str, np.ndarray], path: str | Path,
                      *, title: str = "", markers: Sequence[float] = ()) -> Path:
    """Each channel against time in its own panel; ``markers`` are vertical lines (s)."""
    fig, axes = plt.subplots(len(channels), 1, figsize=(8, 1.8 * len(channels) + 0.6),
                             sharex=True, squeeze=False)
    for ax, (name, x) in zip(axes[:, 0], channels.items()):
        s, unit = display_scale(name)
        ax.plot(time, np.asarray(x) * s, lw=0.7)
        ax.set_ylabel(f"{name}\n[{unit}]" if unit else name, fontsize=8)
        for m in markers:
            ax.axvline(m, color="0.6", lw=0.6)
    axes[-1, 0].set_xlabel("time [s]")
    fig.suptitle(title)
    return _save(fig, path)
