"""Per-test-point analysis and the flutter monitor across points (pure; no rclpy).

One code path serves the live analyzer node and the offline analysis of a bag:

* :class:`PointSegmenter` — fed the measurement stream sample by sample (and the programme's
  point-start marks when there is a programme), it cuts it into test points, each analysed over
  its last airspeed plateau lasting at least ``min_dwell`` seconds; ramps are skipped.
* :func:`analyze_point` — one point: spectra, envelope growth, and then
  - a decaying response (after a pluck or a burst): modal identification of the free decay
    (matrix pencil or ERA, stabilised) from the largest response onward, and the envelope
    margin;
  - a steady or growing one: LCO bounds, frequency and phases over the last
    ``lco_window`` seconds, and the motion class;
  - a steady *random* one (the blade buffeted by tunnel turbulence, no pluck): output-only
    modal identification (SSI-cov) over the whole plateau after ``settle_time``;
  - a sine command (``cam_pitch`` or ``table_acceleration`` oscillating): the first-harmonic
    response against the command and a stroboscopic classification.
* :class:`FlutterMonitor` — tracks modes over the points (V-g, V-f) and predicts the flutter
  speed by the three estimators of :mod:`blade_analysis.prediction`, with the alarm.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from . import classify, forced, lco, modal, prediction, spectra, tracking

__all__ = ["PointSettings", "TestPoint", "PointResult", "PointSegmenter", "analyze_point",
           "FlutterMonitor", "FlutterSummary", "analyze_and_predict"]

FloatArray = NDArray[np.float64]

#: Crest factor (largest half peak-to-peak after the largest deviation, over the standard
#: deviation of the last fifth of the point) above which a point holds a transient (a pluck)
#: and not only a stationary random response.
TRANSIENT_CREST = 6.0

#: The command channels that can carry a sine excitation (measurement names).
COMMAND_CHANNELS = ("cam_pitch", "table_acceleration")


@dataclass(frozen=True)
class PointSettings:
    """Settings of the per-point analysis (SI; see msg_docs/nodes/analyzer.md)."""

    channels: tuple[str, ...] = ("tip_twist", "tip_flap", "tip_lag", "root_pitch")
    reference: str = "tip_twist"
    airspeed_channel: str = "airspeed"
    airspeed_tolerance: float = 0.01          # m/s
    min_dwell: float = 1.0                    # s
    max_point_duration: float = 300.0         # s kept per point (the latest)
    max_frequency: float = 40.0               # Hz, highest mode identified
    modal_method: str = "mp"                  # "mp" or "era"
    decay_floor: float = 0.02                 # decay analysed until the envelope < this × peak
    max_decay: float = 4.0                    # s
    lco_window: float = 10.0                  # s, the latest part of a point for LCO metrics
    settle_ratio: float = 0.25                # final/initial amplitude below which it decays
    growth_rel_tol: float = 2e-3
    growth_abs_tol: float = 0.05              # 1/s
    noise_floor: float = 1e-7                 # RMS below which a channel is quiet
    air_density: float = 1.225                # kg/m³ (Table 1)
    flutter_margin: float = 0.15              # alarm when V_F < U (1 + margin)
    # alarm when the critical ζ falls below; off by default because model II's lag mode has
    # no damping at all at θ₀ = 0 (no structural damping, Eq. 5 loads); 0.015 = MIL-A-8870C
    min_damping: float = 0.0
    spectrum: spectra.SpectrumSettings = spectra.SpectrumSettings(lines=800)
    # output-only identification of a random (turbulence-driven) response
    output_only: bool = True                  # SSI-cov on a steady random response
    settle_time: float = 2.0                  # s skipped at the start of the plateau
    ssi_lag_time: float = 0.25                # s of correlation lags (≈ 3 decay times at ζ 0.1)
    ssi_oversampling: float = 4.0             # decimated to this × max_frequency
    min_output_only_duration: float = 20.0    # s of random response needed

    def __post_init__(self) -> None:
        if self.reference not in self.channels:
            raise ValueError(f"reference {self.reference!r} is not among channels {self.channels}")
        if self.modal_method not in ("mp", "era"):
            raise ValueError(f"modal_method={self.modal_method!r}: choose 'mp' or 'era'")
        for name in ("airspeed_tolerance", "min_dwell", "max_frequency", "max_decay",
                     "lco_window", "air_density"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name}={value!r} must be finite and > 0")


@dataclass
class TestPoint:
    """The samples of one airspeed plateau."""

    __test__ = False   # not a pytest class

    index: int
    airspeed: float
    sample_rate: float
    times: FloatArray
    data: dict[str, FloatArray]
    programme_point: int | None = None     # index in the test programme, if marked
    gaps: int | None = None                # samples the stream missed here (PointSegmenter)

    @property
    def duration(self) -> float:
        return float(self.times[-1] - self.times[0]) if self.times.size else 0.0

    @property
    def missing_samples(self) -> int:
        """Samples of the sample grid this point should hold and does not (lost on the way: a
        subscriber that fell behind): what the segmenter counted in the stream (``gaps``:
        also before the first sample, back to the point's start), else the holes between the
        first and the last stamp."""
        holes = 0
        if self.times.size >= 2:
            span = int(round((self.times[-1] - self.times[0]) * self.sample_rate)) + 1
            holes = max(0, span - int(self.times.size))
        return max(holes, self.gaps or 0)


@dataclass
class PointResult:
    """Everything measured at one test point (JSON-ready through :meth:`as_dict`)."""

    index: int
    airspeed: float
    start: float
    duration: float
    motion: str
    growth: lco.Growth
    dominant_frequency: float
    flatness: float
    harmonics: dict[str, float]
    modes: list[modal.Mode] = field(default_factory=list)
    envelope_margin: float | None = None
    lco: lco.LCOMetrics | None = None
    classification: classify.Classification | None = None
    forced: forced.ForcedPoint | None = None
    notes: list[str] = field(default_factory=list)
    programme_point: int | None = None
    means: dict[str, float] = field(default_factory=dict)
    missing_samples: int = 0        # holes in the record: then motion "incomplete", no analysis

    def as_dict(self) -> dict[str, Any]:
        out: dict[str, Any] = {
            "index": self.index, "airspeed_m_s": self.airspeed, "start_s": self.start,
            "duration_s": self.duration, "motion": self.motion,
            "growth_rate_per_s": self.growth.rate, "growth_rate_std": self.growth.rate_std,
            "state": self.growth.state, "dominant_frequency_hz": self.dominant_frequency,
            "spectral_flatness": self.flatness, "harmonics": self.harmonics,
            "modes": [m.as_dict() for m in self.modes], "envelope_margin": self.envelope_margin,
            "notes": self.notes, "programme_point": self.programme_point, "means": self.means,
            "missing_samples": self.missing_samples}
        if self.lco is not None:
            out["lco"] = {"frequency_hz": self.lco.frequency, "reference": self.lco.reference,
                          "phase_deg": self.lco.phase_deg,
                          "bounds": {c: {"upper": b.upper, "lower": b.lower,
                                         "amplitude_cv": b.amplitude_cv, "cycles": b.cycles}
                                     for c, b in self.lco.bounds.items()}}
        if self.classification is not None:
            out["classification"] = self.classification.as_dict()
        if self.forced is not None:
            out["forced"] = self.forced.as_dict()
        return out


class PointSegmenter:
    """Cuts a sample stream into test points; :meth:`add`, :meth:`mark` and :meth:`close`
    return the points they close (a list, usually empty).

    Two ways to find the points:

    * **programme marks** — :meth:`mark` with the start time of each programme point (the
      ``time`` key of ``/excitation/programme``). A point is the samples from one mark to the
      next, analysed over its last airspeed plateau with U > 0 lasting ``min_dwell`` (so the
      ramp at the start and, after a safety stop, the ramp down are left out). The partition
      depends only on the stamps, so a mark arriving after some of its samples (live) splits
      the buffer exactly where the same mark known in advance (offline) would have.
    * **airspeed plateaus** — without marks: a point is a plateau of the airspeed channel
      (constant within ``airspeed_tolerance``) lasting ``min_dwell``; consecutive points at the
      same airspeed are then one point.
    """

    def __init__(self, channels: Sequence[str], sample_rate: float,
                 settings: PointSettings = PointSettings()) -> None:
        self.channels = list(dict.fromkeys([*channels, *COMMAND_CHANNELS]))
        self.sample_rate = sample_rate
        self.settings = settings
        self._capacity = max(1, int(settings.max_point_duration * sample_rate))
        self._buffer = _SampleBuffer(len(self.channels), self._capacity)
        self._marks: list[tuple[float, int | None]] = []    # future marks, sorted
        self._segment: tuple[float, int | None] | None = None  # (start, programme index)
        self.count = 0
        # samples the stream missed: (stamp of the sample after the hole, samples missing),
        # for the samples buffered; and the grid index of the last sample seen
        self._gaps: list[tuple[float, int]] = []
        self._last_index: int | None = None
        self.missing = 0                       # in all, over the stream

    # ---------------------------------------------------------------- input
    def add(self, stamp: float, values: Mapping[str, float]) -> list[TestPoint]:
        """Append one sample; returns the points it closes."""
        out: list[TestPoint] = []
        while self._marks and self._marks[0][0] <= stamp:
            out += self._split(*self._marks.pop(0))
        u = values.get(self.settings.airspeed_channel, math.nan)
        buffer = self._buffer
        if self._segment is None and len(buffer) and \
                not abs(u - buffer.speeds[0]) <= self.settings.airspeed_tolerance:
            out += self._flush()
        self._count_gap(stamp)
        buffer.append(stamp, [values.get(c, math.nan) for c in self.channels], u)
        return out

    def _count_gap(self, stamp: float) -> None:
        """Samples missing on the grid before this one: since the last sample seen, but not
        before the start of the point in progress (a mark) if it began in the hole."""
        index = int(round(stamp * self.sample_rate))
        last, self._last_index = self._last_index, index
        first_expected = None if last is None else last + 1
        if self._segment is not None:
            # (the first sample of a rig is sample 1, at 1/f_s: sample 0 is its initial state)
            start = max(1, int(math.ceil(self._segment[0] * self.sample_rate - 1e-6)))
            if first_expected is None or not len(self._buffer):
                # the point's first sample: the hole back to its start counts (a mark known
                # before its samples; an analyzer that joined late misses the start too)
                first_expected = start if first_expected is None else max(first_expected, start)
        if first_expected is not None and index > first_expected:
            missing = index - first_expected
            self._gaps.append((stamp, missing))
            self.missing += missing

    def mark(self, time: float, index: int | None = None) -> list[TestPoint]:
        """A programme point starts at ``time`` (sim s); ``index`` labels it."""
        if self._segment is not None and time <= self._segment[0]:
            return []                                   # old or repeated mark
        if len(self._buffer) and self._buffer.times[-1] >= time:
            return self._split(time, index)             # late: split what is buffered
        self._marks.append((time, index))
        self._marks.sort(key=lambda m: m[0])
        return []

    def close(self) -> list[TestPoint]:
        """End of the stream: the point in progress, if it qualifies."""
        return self._flush()

    # ---------------------------------------------------------------- internals
    def _split(self, time: float, index: int | None) -> list[TestPoint]:
        buffer = self._buffer
        k = int(np.searchsorted(buffer.times, time, side="left"))
        head = (buffer.times[:k].copy(), buffer.rows[:k].copy(), buffer.speeds[:k].copy())
        head_gaps = [g for g in self._gaps if g[0] < time]
        self._gaps = [g for g in self._gaps if g[0] >= time]
        if k < len(buffer) and not any(g[0] == buffer.times[k] for g in self._gaps):
            # a late mark: the new point's first sample is buffered; a hole between the mark
            # and it is the new point's
            start = max(1, int(math.ceil(time * self.sample_rate - 1e-6)))
            first = int(round(buffer.times[k] * self.sample_rate))
            if first > start:
                self._gaps.insert(0, (float(buffer.times[k]), first - start))
                self.missing += first - start
        buffer.drop(k)
        label = self._segment[1] if self._segment is not None else None
        self._segment = (time, index)
        point = self._make(*head, label, head_gaps)
        return [point] if point is not None else []

    def _flush(self) -> list[TestPoint]:
        label = self._segment[1] if self._segment is not None else None
        buffer = self._buffer
        point = self._make(buffer.times.copy(), buffer.rows.copy(), buffer.speeds.copy(), label,
                           self._gaps)
        self._gaps = []
        buffer.drop(len(buffer))
        return [point] if point is not None else []

    def _make(self, t: np.ndarray, rows: np.ndarray, u: np.ndarray, label: int | None,
              gaps: Sequence[tuple[float, int]] = ()) -> TestPoint | None:
        """The last plateau with U > 0 lasting ``min_dwell`` among the samples, as a point."""
        if not t.size:
            return None
        tol = self.settings.airspeed_tolerance
        end = u.size
        while end > 0:
            last = u[end - 1]
            if not math.isfinite(last):
                end -= 1
                continue
            off = np.flatnonzero(~(np.abs(u[:end] - last) <= tol))
            begin = int(off[-1]) + 1 if off.size else 0
            if last > 0 and t[end - 1] - t[begin] >= self.settings.min_dwell:
                block = rows[begin:end]
                data = {c: block[:, i] for i, c in enumerate(self.channels)}
                data[self.settings.airspeed_channel] = u[begin:end]
                # the holes that end within the plateau (one that ends at its first sample
                # may have hidden its start)
                missing = sum(n for stamp, n in gaps if t[begin] <= stamp <= t[end - 1])
                point = TestPoint(self.count, float(last), self.sample_rate, t[begin:end], data,
                                  label, gaps=missing)
                self.count += 1
                return point
            end = begin
        return None


class _SampleBuffer:
    """The samples of the point in progress: stamps, rows of channel values and airspeeds in
    numpy arrays, at most ``capacity`` (the oldest are dropped), appended in amortised O(1)
    (a list of rows per sample cost ~0.7 kB each and O(n) to drop the oldest)."""

    def __init__(self, channels: int, capacity: int) -> None:
        self.capacity = capacity
        size = min(capacity, 4096)
        self._t = np.empty(size)
        self._rows = np.empty((size, channels))
        self._u = np.empty(size)
        self._start = self._end = 0

    def __len__(self) -> int:
        return self._end - self._start

    @property
    def times(self) -> np.ndarray:
        return self._t[self._start:self._end]

    @property
    def rows(self) -> np.ndarray:
        return self._rows[self._start:self._end]

    @property
    def speeds(self) -> np.ndarray:
        return self._u[self._start:self._end]

    def append(self, stamp: float, row: Sequence[float], speed: float) -> None:
        if len(self) == self.capacity:
            self._start += 1                                    # drop the oldest
        if self._end == self._t.size:
            self._make_room()
        self._t[self._end] = stamp
        self._rows[self._end] = row
        self._u[self._end] = speed
        self._end += 1

    def drop(self, count: int) -> None:
        """Forget the oldest ``count`` samples."""
        self._start = min(self._end, self._start + count)
        if self._start == self._end:
            self._start = self._end = 0

    def _make_room(self) -> None:
        n = len(self)
        limit = self.capacity + self.capacity // 8 + 1
        if n * 2 > self._t.size and self._t.size < limit:      # grow, to 9/8 × capacity
            size = min(max(2 * self._t.size, 2 * n), limit)
            t, rows, u = np.empty(size), np.empty((size, self._rows.shape[1])), np.empty(size)
        else:                                                   # compact in place
            t, rows, u = self._t, self._rows, self._u
        t[:n] = self._t[self._start:self._end]
        rows[:n] = self._rows[self._start:self._end]
        u[:n] = self._u[self._start:self._end]
        self._t, self._rows, self._u = t, rows, u
        self._start, self._end = 0, n


def _command_frequency(point: TestPoint, settings: PointSettings) -> tuple[str, float] | None:
    """(channel, frequency) of a sine command in the point, if one is present."""
    for name in COMMAND_CHANNELS:
        x = point.data.get(name)
        if x is None or not np.all(np.isfinite(x)) or np.std(x) <= 1e-12:
            continue
        f, p = spectra.power_spectrum(x, point.sample_rate, settings.spectrum)
        peak = spectra.dominant_peak(f, p)
        if peak is not None and spectra.spectral_flatness(p) < 0.05:
            n = min(x.size, int(settings.lco_window * point.sample_rate))
            return name, forced.refine_frequency(x[-n:], point.sample_rate, peak.frequency,
                                                 span=f[1] - f[0])
    return None


def analyze_point(point: TestPoint, settings: PointSettings = PointSettings()) -> PointResult:
    """Analyse one test point (see the module docstring for the branches)."""
    fs = point.sample_rate
    channels = [c for c in settings.channels if c in point.data
                and np.all(np.isfinite(point.data[c]))]
    notes: list[str] = []
    missing = point.missing_samples
    if missing:
        # a record with holes is not identified as if it were whole (issue 25): spectra,
        # decay fits and classes of a gappy record are wrong without saying so
        notes.append(f"{missing} samples missing of {missing + point.times.size}: not analysed")
        return PointResult(point.index, point.airspeed, float(point.times[0]), point.duration,
                           "incomplete", lco.Growth(math.nan, math.nan, math.nan, "incomplete"),
                           math.nan, math.nan, {}, notes=notes,
                           programme_point=point.programme_point, missing_samples=missing)
    if settings.reference not in channels:
        raise ValueError(f"reference channel {settings.reference!r} missing or not finite")
    ref = point.data[settings.reference]
    f, p = spectra.power_spectrum(ref, fs, settings.spectrum)
    peak = spectra.dominant_peak(f, p)
    f0 = peak.frequency if peak else 0.0
    flat = spectra.spectral_flatness(p)
    harm = spectra.harmonic_content(f, p, f0) if f0 > 0 else {}
    growth = lco.envelope_growth(ref, fs, frequency=f0 or None, rel_tol=settings.growth_rel_tol,
                                 abs_tol=settings.growth_abs_tol,
                                 noise_floor=settings.noise_floor)
    tail = max(2, min(ref.size, int(settings.lco_window * fs)) // 2)
    means = {c: float(np.mean(point.data[c][-tail:])) for c in channels}
    result = PointResult(point.index, point.airspeed, float(point.times[0]), point.duration,
                         growth.state, growth, f0, flat, harm, notes=notes,
                         programme_point=point.programme_point, means=means)
    if growth.state == "quiet":
        return result
    command = _command_frequency(point, settings)
    settled = False
    if growth.state in ("steady", "decaying") and command is None:
        # A disturbance that dies out to a small residual motion (a rest position by a
        # freeplay edge, paper Fig. 8) is a decay even if the tail is a steady wiggle.
        start = int(np.argmax(np.abs(ref - np.median(ref))))
        head = ref[start:start + int(fs)]
        ending = ref[-max(int(min(2.0, 0.2 * point.duration) * fs), 2):]
        a0, a1 = 0.5 * np.ptp(head), 0.5 * np.ptp(ending)
        settled = bool(start < ref.size - ending.size and a1 < settings.settle_ratio * a0)
        if settled and growth.state == "steady":
            notes.append(f"settles: amplitude {a0:.4g} → {a1:.4g} "
                         f"(< {settings.settle_ratio:g} of the initial)")
        # A random (turbulence-driven) response is not a free decay, whatever its envelope
        # does by chance: no transient stands out (crest a0 / σ_tail below TRANSIENT_CREST,
        # where a Gaussian response over 10⁴ cycles reaches ≈ 4.3) and the class is random.
        sigma_tail = float(np.std(ref[-max(2, ref.size // 5):]))
        transient = a0 > TRANSIENT_CREST * sigma_tail
        if not transient and settings.output_only:
            n = min(ref.size, int(settings.lco_window * fs))
            if classify.classify_motion(ref[-n:], fs, settings=settings.spectrum
                                        ).label == "random":
                settled = False
                if growth.state != "steady":
                    notes.append(f"random response: the {growth.state} envelope is not a "
                                 f"free decay (crest {a0 / sigma_tail:.2g} σ)")
                growth = dataclasses.replace(growth, state="steady")
                result.growth = growth
                result.motion = "steady"
    if (growth.state == "decaying" or settled) and command is None:
        start = int(np.argmax(np.abs(ref - np.mean(ref[-max(1, ref.size // 5):]))))
        decay = ref[start:]
        env = np.abs(decay - np.mean(decay[-max(1, decay.size // 5):]))
        running = np.maximum.accumulate(env[::-1])[::-1]          # the envelope's upper hull
        below = np.flatnonzero(running < settings.decay_floor * running[0])
        stop = int(below[0]) if below.size else decay.size
        stop = min(max(stop, int(0.5 * fs)), int(settings.max_decay * fs), decay.size)
        block = np.column_stack([point.data[c][start:start + stop] for c in channels])
        try:
            result.modes = modal.identify_free_decay(
                block, fs, method=settings.modal_method, max_frequency=settings.max_frequency,
                channels=channels)
        except (ValueError, np.linalg.LinAlgError) as exc:
            notes.append(f"modal identification failed: {exc}")
        if stop >= int(0.5 * fs):
            result.envelope_margin = prediction.envelope_margin(block, fs)
        notes.append(f"free decay {start / fs:.3f}–{(start + stop) / fs:.3f} s into the point")
        result.motion = "decaying"
        return result
    n = min(ref.size, int(settings.lco_window * fs))
    window = {c: point.data[c][-n:] for c in channels}
    result.lco = lco.lco_metrics(window, fs, reference=settings.reference,
                                 settings=settings.spectrum, rel_tol=settings.growth_rel_tol,
                                 abs_tol=settings.growth_abs_tol,
                                 noise_floor={c: settings.noise_floor for c in channels})
    if command is not None:
        name, fc = command
        try:
            result.forced = forced.first_harmonic_response(window[settings.reference],
                                                           point.data[name][-n:], fs, fc)
        except ValueError as exc:
            notes.append(f"forced response: {exc}")
        result.classification = classify.classify_motion(window[settings.reference], fs,
                                                         forcing_period=1.0 / fc,
                                                         settings=settings.spectrum)
        notes.append(f"sine command on {name} at {fc:.4g} Hz")
    else:
        result.classification = classify.classify_motion(
            window[settings.reference], fs, dominant_frequency=result.lco.frequency or None,
            settings=settings.spectrum)
        if growth.state == "steady" and result.classification.label == "random" \
                and settings.output_only:
            _output_only_modes(point, channels, settings, result)
    if growth.state == "growing":
        result.motion = "growing"
    elif result.classification.label == "periodic":
        result.motion = "forced periodic" if command else "lco"
        if result.classification.period and result.classification.period > 1:
            result.motion += f" period-{result.classification.period}"
    else:
        result.motion = result.classification.label
    return result


def _output_only_modes(point: TestPoint, channels: list[str], settings: PointSettings,
                       result: PointResult) -> None:
    """SSI-cov modes of a random response (turbulence between plucks) into ``result``."""
    fs = point.sample_rate
    start = int(settings.settle_time * fs)
    length = point.times.size - start
    if length < settings.min_output_only_duration * fs:
        result.notes.append(f"random response: {length / fs:.1f} s after settling is shorter "
                            f"than the {settings.min_output_only_duration:g} s output-only "
                            f"identification needs")
        return
    block = np.column_stack([point.data[c][start:] for c in channels])
    rate = settings.ssi_oversampling * settings.max_frequency
    lags = max(8, int(round(settings.ssi_lag_time * fs / max(1, int(fs // rate)))))
    try:
        modes = modal.identify_output_only(
            block, fs, max_frequency=settings.max_frequency, lags=lags, channels=channels,
            oversampling=settings.ssi_oversampling)
    except (ValueError, np.linalg.LinAlgError) as exc:
        result.notes.append(f"output-only identification failed: {exc}")
        return
    # A stationary response has no unstable mode (it would grow): a pole with ζ < 0 here is
    # estimation noise, and must not start a critical track or an alarm.
    unstable = [m for m in modes if m.damping_ratio < 0.0]
    if unstable:
        result.notes.append("output-only: dropped poles with negative damping in a stationary "
                            "response: " + ", ".join(f"{m.frequency:.4g} Hz ζ "
                                                     f"{m.damping_ratio:.3g}" for m in unstable))
    result.modes = [m for m in modes if m.damping_ratio >= 0.0]
    result.notes.append(f"output-only (SSI-cov, {lags} lags) over {length / fs:.1f} s of "
                        f"random response")


class FlutterMonitor:
    """Mode tracks and flutter predictions over the test points seen so far."""

    def __init__(self, settings: PointSettings = PointSettings()) -> None:
        self.settings = settings
        self.results: list[PointResult] = []

    def add(self, result: PointResult) -> None:
        self.results.append(result)

    @property
    def modal_points(self) -> list[PointResult]:
        return [r for r in self.results if r.modes]

    def tracks(self) -> list[tracking.Track]:
        return tracking.track_modes([(r.airspeed, r.modes) for r in self.modal_points])

    def summary(self) -> FlutterSummary:
        """The three estimators, the critical mode, the alarm."""
        s = self.settings
        tracks = self.tracks()
        crit = tracking.critical_track(tracks)
        current = max((r.airspeed for r in self.results), default=0.0)
        if crit is None:
            return FlutterSummary(len(self.modal_points), [
                prediction.refused(m, 0, "no identified modes")
                for m in ("damping extrapolation", "Zimmerman-Weissenburger",
                          "envelope function")], [], None, None, current)
        preds = [prediction.damping_extrapolation(crit.speeds, crit.damping, crit.damping_std,
                                                  density=s.air_density)]
        pair = tracking.coupling_pair(tracks)
        partner = pair[1] if pair is not None else None
        if partner is not None:
            common = [u for u in crit.speeds if u in partner.speeds]
            rows, stds = [], []
            for u in common:
                a, b = crit.mode_at(u), partner.mode_at(u)
                rows.append((a.frequency, a.damping_ratio, b.frequency, b.damping_ratio))
                stds.append((a.frequency_std, a.damping_std, b.frequency_std, b.damping_std))
            preds.append(prediction.zimmerman_weissenburger(common, rows, stds,
                                                            density=s.air_density))
        else:
            preds.append(prediction.refused("Zimmerman-Weissenburger", len(crit.speeds),
                                            "no second mode tracked"))
        env = [(r.airspeed, r.envelope_margin) for r in self.results
               if r.envelope_margin is not None]
        preds.append(prediction.envelope_prediction([u for u, _ in env], [g for _, g in env]))
        alarm = prediction.flutter_alarm(preds, current, s.flutter_margin)
        if s.min_damping > 0 and crit.modes[-1].damping_ratio < s.min_damping:
            alarm.append(f"critical damping {crit.modes[-1].damping_ratio:.4f} < {s.min_damping}")
        return FlutterSummary(len(self.modal_points), preds, alarm, crit.index,
                              None if partner is None else partner.index, current)

    def predictions(self) -> dict[str, Any]:
        """:meth:`summary` as JSON-ready dicts."""
        return self.summary().as_dict()


@dataclass(frozen=True)
class FlutterSummary:
    """The flutter monitor after a point: the three predictions, the alarm (the methods whose
    V_F is below U (1 + margin), and a low critical damping) and the tracks they used."""

    points: int                                   # points with identified modes
    predictions: list[prediction.Prediction]
    alarm: list[str]
    critical_track: int | None
    partner_track: int | None
    current_airspeed: float                       # m/s, the highest point so far

    def prediction(self, method: str) -> prediction.Prediction:
        return next(p for p in self.predictions if p.method == method)

    def as_dict(self) -> dict[str, Any]:
        return {"points": self.points, "predictions": [p.as_dict() for p in self.predictions],
                "alarm": list(self.alarm), "critical_track": self.critical_track,
                "partner_track": self.partner_track,
                "current_airspeed_m_s": self.current_airspeed}


def analyze_and_predict(point: TestPoint, settings: PointSettings,
                        previous: Sequence[PointResult]) -> tuple[PointResult, FlutterSummary]:
    """One point's result and the flutter summary over ``previous`` + it (for a worker
    process: everything it needs comes in the arguments).

    Run on one BLAS thread (threadpoolctl), here as in the live node's worker: a multi-threaded
    SVD or solve rounds differently, and the offline numbers must equal the live ones whatever
    the calling process's BLAS threads (campaign 02 differed at 2 of 9 points with 2 threads).
    """
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1, user_api="blas"):
        monitor = FlutterMonitor(settings)
        for r in previous:
            monitor.add(r)
        result = analyze_point(point, settings)
        monitor.add(result)
        return result, monitor.summary()
