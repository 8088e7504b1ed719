"""Mode tracking across airspeed points: V-g and V-f tables (pure; no rclpy).

Modes identified at successive airspeeds are linked by an optimal assignment (Hungarian,
``scipy.optimize.linear_sum_assignment``) on the cost |Δf|/f + w·(1 − MAC), where MAC compares
the mode shapes over the measured channels (flap, lag, twist, strain), each channel weighted by the inverse of
its largest shape component so that units do not decide the MAC. Links with
|Δf|/f > ``frequency_gate`` or MAC < ``mac_gate`` are refused and the mode starts a new track.
The two coupling modes (for the Zimmerman–Weissenburger margin) are the pair of tracks whose
frequency gap shrinks the most, relative to the gap; the flutter-critical one is the less
damped of the two. Without a closing pair, the least damped track is critical.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from .modal import Mode, mac

__all__ = ["Track", "track_modes", "critical_track", "coupling_pair", "vg_table"]


@dataclass
class Track:
    """One mode followed over airspeed."""

    index: int
    speeds: list[float] = field(default_factory=list)
    modes: list[Mode] = field(default_factory=list)

    @property
    def frequency(self) -> np.ndarray:
        return np.array([m.frequency for m in self.modes])

    @property
    def damping(self) -> np.ndarray:
        return np.array([m.damping_ratio for m in self.modes])

    @property
    def frequency_std(self) -> np.ndarray:
        return np.array([m.frequency_std for m in self.modes])

    @property
    def damping_std(self) -> np.ndarray:
        return np.array([m.damping_std for m in self.modes])

    def at(self, speed: float) -> Mode | None:
        for u, m in zip(self.speeds, self.modes):
            if u == speed:
                return m
        return None

    def mode_at(self, speed: float) -> Mode:
        """The mode at one of this track's ``speeds`` (KeyError at any other)."""
        mode = self.at(speed)
        if mode is None:
            raise KeyError(f"no mode of this track at {speed} m/s")
        return mode


def track_modes(points: Sequence[tuple[float, Sequence[Mode]]], *, frequency_gate: float = 0.25,
                mac_gate: float = 0.3, mac_weight: float = 0.5) -> list[Track]:
    """Link the modes of each (airspeed, modes) point to the tracks of the previous points."""
    tracks: list[Track] = []
    # Channels come in mixed units (m, rad, strain): weight each by the inverse of its largest
    # shape component over all points, so that MAC compares shapes, not units.
    sizes = {m.shape.size for _, modes in points for m in modes}
    weight = None
    if len(sizes) == 1:
        peak = np.max(np.abs(np.array([m.shape for _, modes in points for m in modes])), axis=0)
        weight = np.where(peak > 0, 1.0 / np.where(peak > 0, peak, 1.0), 0.0)

    def shape_mac(a: Mode, b: Mode) -> float:
        if weight is None:
            return 1.0
        return mac(a.shape * weight, b.shape * weight)

    for speed, modes in points:
        live = [t for t in tracks if t.modes]
        cost = np.full((len(live), len(modes)), math.inf)
        for i, t in enumerate(live):
            last = t.modes[-1]
            for j, m in enumerate(modes):
                df = abs(m.frequency - last.frequency) / last.frequency
                similarity = shape_mac(last, m)
                if df <= frequency_gate and similarity >= mac_gate:
                    cost[i, j] = df + mac_weight * (1.0 - similarity)
        assigned: set[int] = set()
        if live and modes:
            finite = np.where(np.isfinite(cost), cost, 1e6)
            rows, cols = linear_sum_assignment(finite)
            for i, j in zip(rows, cols):
                if np.isfinite(cost[i, j]):
                    live[i].speeds.append(float(speed))
                    live[i].modes.append(modes[j])
                    assigned.add(int(j))
        for j, m in enumerate(modes):
            if j not in assigned:
                tracks.append(Track(len(tracks), [float(speed)], [m]))
    return tracks


def coupling_pair(tracks: Sequence[Track], *, min_common: int = 2
                  ) -> tuple[Track, Track] | None:
    """(critical, partner): the pair of tracks whose frequency gap closes the most, relative to
    the gap, over their common airspeeds (binary coalescence flutter); the critical one is the
    less damped at the latest common point. None if no gap closes."""
    best, best_score = None, 0.0
    for i, a in enumerate(tracks):
        for b in tracks[i + 1:]:
            common = [u for u in a.speeds if u in b.speeds]
            if len(common) < min_common:
                continue
            gap = [abs(a.mode_at(u).frequency - b.mode_at(u).frequency) for u in common]
            score = (gap[0] - gap[-1]) / max(gap[0], 1e-12)
            if score > best_score:
                best, best_score = (a, b, common[-1]), score
    if best is None:
        return None
    a, b, last = best
    return (a, b) if a.mode_at(last).damping_ratio <= b.mode_at(last).damping_ratio else (b, a)


def critical_track(tracks: Sequence[Track], *, min_points: int = 2) -> Track | None:
    """The flutter-critical track: the less damped of the coalescing pair, or else the least
    damped track (with ≥ ``min_points`` points) at the latest airspeed it reaches."""
    pair = coupling_pair(tracks)
    if pair is not None:
        return pair[0]
    candidates = [t for t in tracks if len(t.speeds) >= min_points] or list(tracks)
    if not candidates:
        return None
    latest = max(t.speeds[-1] for t in candidates)
    here = [t for t in candidates if t.speeds[-1] == latest]
    return min(here, key=lambda t: t.modes[-1].damping_ratio)


def vg_table(tracks: Sequence[Track]) -> list[dict[str, float | int]]:
    """Rows (track, airspeed, f, σ_f, ζ, σ_ζ, g = 2ζ) for the V-g / V-f plots and reports."""
    rows = []
    for t in tracks:
        for u, m in zip(t.speeds, t.modes):
            rows.append({"track": t.index, "airspeed_m_s": u, "frequency_hz": m.frequency,
                         "frequency_std_hz": m.frequency_std, "damping_ratio": m.damping_ratio,
                         "damping_std": m.damping_std, "g": 2 * m.damping_ratio})
    return rows
