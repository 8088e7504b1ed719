"""Motion classification: periodic (period-n), quasi-periodic, chaotic, random or indeterminate.

Pure (no rclpy). The decision combines five independent features (analysis.md §3, §5 item 11),
because each one alone misleads:

* **Poincaré section** — autonomous motion: the successive maxima of the channel (the section
  ẋ = 0, ẍ < 0, parabola-refined); forced motion: stroboscopic samples at a fixed phase of the
  excitation period. :func:`period_count` finds the smallest n with p[k+n] ≈ p[k].
* **Line structure of the PSD** — spectral flatness (Wiener entropy) of the record.
* **0-1 test for chaos** — Gottwald & Melbourne, SIAM J. Appl. Dyn. Syst. 8(1), 2009
  (correlation method, median over 100 random c ∈ (π/5, 4π/5)), on the section points.
  K ≈ 0 regular, K ≈ 1 chaotic — but also ≈ 1 for noise (Hu et al., PRE 72, 056207, 2005).
* **Determinism check** — one-step nearest-neighbour prediction error of the delay-embedded
  section sequence against 19 IAAFT surrogates (Schreiber & Schmitz, PRL 77, 1996): better
  than every surrogate and by ≥ 5 of their standard deviations, so that noise is never called
  chaos.
* **Line count** — how many spectral lines hold 99.5 % of the power above the noise floor: a
  line spectrum (periodic, quasi-periodic) needs few, chaos and noise a continuum.

Rules: see :func:`classify_motion`. The section is taken on the record low-passed at 6 × the
reference frequency, and the repeat tolerance widens with the noise left in it, so that 5 %
sensor noise does not hide a period.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import signal as sps
from scipy.spatial import cKDTree

from .spectra import SpectrumSettings, power_spectrum, spectral_flatness

__all__ = ["Classification", "LineSpectrum", "line_spectrum", "poincare_maxima", "stroboscopic", "period_count",
           "zero_one_test", "iaaft_surrogate", "determinism", "classify_motion"]

FloatArray = NDArray[np.float64]

#: Fewest section points on which chaos is told from random motion (the 0-1 and determinism
#: tests): with 50 stroboscopic points the forced Duffing-Ueda attractor is predicted no better
#: than its surrogates; with 160-200 it is. Below this, a continuous spectrum is "indeterminate".
MIN_SECTION_POINTS = 100


@dataclass(frozen=True)
class Classification:
    """Result of :func:`classify_motion`; ``label`` ∈ periodic, quasi-periodic, chaotic, random,
    indeterminate."""

    label: str
    period: int | None
    k_statistic: float | None
    flatness: float
    deterministic: bool | None
    section_points: int
    reasons: list[str] = field(default_factory=list)

    def as_dict(self) -> dict[str, object]:
        return asdict(self)

    @property
    def description(self) -> str:
        return f"period-{self.period}" if self.label == "periodic" else self.label


def poincare_maxima(x: FloatArray, sample_rate: float, *, min_distance: float = 0.0,
                    min_prominence: float = 0.05) -> FloatArray:
    """(times [s], values) of the local maxima of x, refined by a parabola through 3 samples.

    Maxima closer than ``min_distance`` seconds to a larger one, or with a prominence below
    ``min_prominence`` × the range of x, are dropped (noise wiggles on flat crests or troughs).
    """
    x = np.asarray(x, float)
    dist = max(1, int(min_distance * sample_rate))
    idx, _ = sps.find_peaks(x, distance=dist, prominence=min_prominence * float(np.ptp(x)))
    idx = idx[(idx > 0) & (idx < x.size - 1)]
    a, b, c = x[idx - 1], x[idx], x[idx + 1]
    den = a - 2 * b + c
    delta = np.where(den < 0, 0.5 * (a - c) / np.where(den < 0, den, -1.0), 0.0)
    values = b - 0.25 * (a - c) * delta
    return np.column_stack([(idx + delta) / sample_rate, values])


def stroboscopic(x: FloatArray, sample_rate: float, period: float, *, phase: float = 0.0,
                 start: float = 0.0) -> FloatArray:
    """x at t = start + phase·period + k·period (linear interpolation)."""
    x = np.asarray(x, float)
    t_end = (x.size - 1) / sample_rate
    t = np.arange(start + phase * period, t_end, period)
    return np.interp(t, np.arange(x.size) / sample_rate, x)


def period_count(points: FloatArray, tolerance: float, *, max_period: int = 8,
                 quantile: float = 1.0) -> int | None:
    """Smallest n ≤ ``max_period`` with the ``quantile`` of |p[k+n] − p[k]| ≤ tolerance (None
    if none); 1.0: every difference.

    Needs at least 3 n points so that the repetition is seen twice. A quantile below 1 (the
    classifier uses 0.95): one section point thrown by a noise spike does not hide the period.
    """
    p = np.asarray(points, float)
    for n in range(1, max_period + 1):
        if p.size < 3 * n:
            return None
        if np.quantile(np.abs(p[n:] - p[:-n]), quantile) <= tolerance:
            return n
    return None


def zero_one_test(phi: FloatArray, *, n_c: int = 100, seed: int = 0) -> float:
    """K ∈ [−1, 1] of the 0-1 test (Gottwald & Melbourne 2009, correlation method).

    For c ∈ (π/5, 4π/5): p_c(n) = Σ_{j≤n} φ_j cos jc, q_c alike with sin; M_c(n) = mean over j
    of |(p,q)(j+n) − (p,q)(j)|², n ≤ N/10; D_c(n) = M_c(n) − ⟨φ⟩²(1 − cos nc)/(1 − cos c);
    K_c = corr(n, D_c(n)); K = median K_c.
    """
    phi = np.asarray(phi, float)
    n_total = phi.size
    if n_total < 20:
        raise ValueError(f"the 0-1 test needs at least 20 samples, got {n_total}")
    rng = np.random.default_rng(seed)
    c = rng.uniform(math.pi / 5, 4 * math.pi / 5, n_c)
    j = np.arange(1, n_total + 1)
    pc = np.cumsum(phi[None, :] * np.cos(np.outer(c, j)), axis=1)
    qc = np.cumsum(phi[None, :] * np.sin(np.outer(c, j)), axis=1)
    ncut = max(3, n_total // 10)
    ns = np.arange(1, ncut + 1)
    mean_sq = np.mean(phi) ** 2
    D = np.empty((n_c, ncut))
    for i, n in enumerate(ns):
        M = np.mean((pc[:, n:] - pc[:, :-n]) ** 2 + (qc[:, n:] - qc[:, :-n]) ** 2, axis=1)
        D[:, i] = M - mean_sq * (1 - np.cos(n * c)) / (1 - np.cos(c))
    nsc = ns - ns.mean()
    Dc = D - D.mean(axis=1, keepdims=True)
    den = np.sqrt(np.sum(nsc ** 2) * np.sum(Dc ** 2, axis=1))
    kc = np.where(den > 0, Dc @ nsc / np.where(den > 0, den, 1.0), 0.0)
    return float(np.median(kc))


def iaaft_surrogate(x: FloatArray, rng: np.random.Generator, iterations: int = 60) -> FloatArray:
    """Iterative amplitude-adjusted Fourier-transform surrogate (Schreiber & Schmitz 1996):
    same amplitude distribution and (nearly) the same power spectrum, randomised phases."""
    x = np.asarray(x, float)
    sorted_x = np.sort(x)
    amplitude = np.abs(np.fft.rfft(x))
    s = rng.permutation(x)
    for _ in range(iterations):
        spec = np.fft.rfft(s)
        s = np.fft.irfft(amplitude * np.exp(1j * np.angle(spec)), x.size)
        s = sorted_x[np.argsort(np.argsort(s))]
    return s


def _prediction_error(x: FloatArray, dim: int = 3, exclusion: int = 2) -> float:
    """Normalised RMS one-step error of nearest-neighbour prediction in a delay embedding."""
    x = (x - np.mean(x)) / (np.std(x) or 1.0)
    emb = np.lib.stride_tricks.sliding_window_view(x, dim)[:-1]
    target = x[dim:]
    tree = cKDTree(emb)
    k = min(2 * exclusion + 2, emb.shape[0] - 1)
    _, nbr = tree.query(emb, k=k + 1)
    far = np.abs(nbr - np.arange(emb.shape[0])[:, None]) > exclusion
    first = np.argmax(far, axis=1)                      # nearest outside the exclusion window
    pred = np.where(far.any(axis=1), target[nbr[np.arange(nbr.shape[0]), first]], 0.0)
    return float(np.sqrt(np.mean((pred - target) ** 2)))


def determinism(points: FloatArray, *, surrogates: int = 19, seed: int = 0,
                dim: int = 3) -> tuple[bool, float, float, float]:
    """(deterministic, error of the data, smallest surrogate error, z-score).

    The one-step prediction error of the data against those of ``surrogates`` IAAFT
    surrogates. Deterministic when the data are predicted better than every surrogate (the
    rank test of Schreiber & Schmitz, α = 1/(surrogates + 1)) *and* by at least
    :data:`DETERMINISM_Z` standard deviations of the surrogate errors: the rank test alone calls
    one random record in twenty deterministic, by construction. On 20-40 s windows chaotic
    sections (Rössler maxima, Duffing-Ueda stroboscopic points) reach z = 7.5-20, random ones
    (lightly damped modes driven by noise) at most 2.8.
    """
    p = np.asarray(points, float)
    rng = np.random.default_rng(seed)
    e_data = _prediction_error(p, dim)
    e_surr = np.array([_prediction_error(iaaft_surrogate(p, rng), dim) for _ in range(surrogates)])
    spread = float(np.std(e_surr, ddof=1)) if surrogates > 1 else 0.0
    z = (float(np.mean(e_surr)) - e_data) / spread if spread > 0 else 0.0
    return bool(e_data < e_surr.min() and z >= DETERMINISM_Z), e_data, float(e_surr.min()), z


#: z-score of the data's prediction error below the surrogates' for "deterministic"
DETERMINISM_Z = 5.0


@dataclass(frozen=True)
class LineSpectrum:
    """How much of a record's power lies in spectral lines (a Hann periodogram of the whole
    window, so that a line is as narrow as the record allows).

    lines : frequencies [Hz] of the fewest peaks whose ±2 bins hold ``LINE_POWER`` of the
        power above the noise floor, strongest first (at most ``MAX_LINES + 1``: more means
        a continuous spectrum). floor : the median PSD level (the sensor noise floor).
    """

    lines: FloatArray
    floor: float
    resolution: float

    @property
    def is_line_spectrum(self) -> bool:
        return 0 < self.lines.size <= MAX_LINES


#: A line spectrum: at most MAX_LINES lines hold LINE_POWER of the power above the noise floor.
#: Measured on 10-s windows: periodic, period-2 and 2-tone quasi-periodic signals need 1-5 lines
#: with 0-5 % sensor noise; the Rössler attractor 22-47, white or narrowband random noise 17-65.
MAX_LINES = 12
LINE_POWER = 0.995


def line_spectrum(x: FloatArray, sample_rate: float, *, halfwidth: int = 2) -> LineSpectrum:
    """The lines of ``x`` (see :class:`LineSpectrum`)."""
    x = np.asarray(x, float)
    f, p = sps.periodogram(x - np.mean(x), fs=sample_rate, window="hann")
    floor = float(np.median(p))
    above = np.maximum(p - floor, 0.0)
    total = float(np.sum(above))
    peaks, _ = sps.find_peaks(p)
    peaks = peaks[np.argsort(p[peaks])[::-1]][:MAX_LINES + 1]
    used = np.zeros(p.size, bool)
    held, lines = 0.0, []
    for i in peaks:
        if total <= 0 or held >= LINE_POWER * total:
            break
        band = slice(max(0, i - halfwidth), i + halfwidth + 1)
        held += float(np.sum(above[band][~used[band]]))
        used[band] = True
        lines.append(f[i])
    if total > 0 and held < LINE_POWER * total:
        lines.append(math.nan)                      # (more than MAX_LINES: continuous)
    return LineSpectrum(np.asarray(lines, float), floor, float(f[1] - f[0]) if f.size > 1 else 0.0)


def _smoothed(x: FloatArray, sample_rate: float, cutoff: float) -> tuple[FloatArray, float]:
    """(x low-passed at ``cutoff`` [Hz] with zero phase, the RMS of the noise left in it).

    The residual noise is extrapolated from what the filter removed, as white noise: its RMS
    scales with √bandwidth. Harmonics above the cutoff count as noise (a safe overestimate).
    """
    nyquist = 0.5 * sample_rate
    if not 0 < cutoff < 0.9 * nyquist or x.size < 64:
        return x, 0.0
    sos = sps.butter(4, cutoff, fs=sample_rate, output="sos")
    smooth = sps.sosfiltfilt(sos, x)
    removed = float(np.std(x - smooth))
    return smooth, removed * math.sqrt(cutoff / (nyquist - cutoff))


def classify_motion(x: FloatArray, sample_rate: float, *, forcing_period: float | None = None,
                    dominant_frequency: float | None = None, period_tolerance: float = 0.02,
                    max_period: int = 8,
                    settings: SpectrumSettings = SpectrumSettings()) -> Classification:
    """Classify a stationary window of one channel (transients already cut).

    forcing_period : for forced motion, the section is stroboscopic at this period; otherwise
        the successive maxima. period_tolerance : repeat tolerance as a fraction of the
        half peak-to-peak amplitude of x, widened to 4√2 × the noise left after smoothing.

    Rules, in order (docs: msg_docs/nodes/analyzer.md, "Motion classes"):

    1. the section repeats with period n ≤ ``max_period`` (95 % of the differences within
       tolerance) on a line spectrum → periodic, period n (needs ≥ 3n section points);
    2. a line spectrum of ≥ 2 lines whose section does not repeat over ≥ 3·``max_period``
       points → quasi-periodic (never chaotic: chaos needs a continuous spectrum);
    3. fewer than ``MIN_SECTION_POINTS`` section points → indeterminate;
    4. 0-1 K > 0.8, deterministic (:func:`determinism`) and a continuous spectrum →
       chaotic; not deterministic → random; otherwise indeterminate.
    """
    x = np.asarray(x, float)
    f, p = power_spectrum(x, sample_rate, settings)
    flat = spectral_flatness(p)
    lines = line_spectrum(x, sample_rate)
    reference = 1.0 / forcing_period if forcing_period else (dominant_frequency or (
        float(lines.lines[0]) if lines.lines.size and np.isfinite(lines.lines[0]) else None))
    smooth, residual = _smoothed(x, sample_rate, 6.0 * reference) if reference else (x, 0.0)
    scale = 0.5 * (float(np.max(smooth)) - float(np.min(smooth)))
    reasons: list[str] = []
    if forcing_period is not None:
        section = stroboscopic(smooth, sample_rate, forcing_period, phase=0.25)
        kind = "stroboscopic"
    else:
        spacing = 0.5 / dominant_frequency if dominant_frequency else 0.0
        section = poincare_maxima(smooth, sample_rate, min_distance=spacing)[:, 1]
        kind = "maxima"
    n_points = int(section.size)
    tolerance = max(period_tolerance * scale, 4.0 * math.sqrt(2.0) * residual)
    period = period_count(section, tolerance, max_period=max_period, quantile=0.95) \
        if scale > 0 else None
    n_lines = "> %d" % MAX_LINES if not lines.is_line_spectrum else str(lines.lines.size)
    reasons.append(f"{n_points} {kind} section points; {n_lines} spectral lines hold "
                   f"{LINE_POWER:.1%} of the power above the noise floor; flatness {flat:.3g}")
    if period is not None and lines.is_line_spectrum:
        reasons.append(f"section repeats with period {period} (tolerance {tolerance:.3g})")
        return Classification("periodic", period, None, flat, None, n_points, reasons)
    if lines.is_line_spectrum and lines.lines.size >= 2 and n_points >= 3 * max_period:
        reasons.append("a line spectrum whose section does not repeat: incommensurate lines")
        return Classification("quasi-periodic", None, None, flat, None, n_points, reasons)
    if n_points < MIN_SECTION_POINTS:
        reasons.append(f"too few section points to tell chaos from random motion "
                       f"(< {MIN_SECTION_POINTS})")
        return Classification("indeterminate", None, None, flat, None, n_points, reasons)
    k = zero_one_test(section)
    det, e_data, e_surr, z = determinism(section)
    reasons.append(f"0-1 K = {k:.3f}; prediction error {e_data:.3g} vs surrogates ≥ {e_surr:.3g}"
                   f" (z = {z:.1f}; deterministic from {DETERMINISM_Z:g})")
    if not lines.is_line_spectrum and k > 0.8 and det:
        label = "chaotic"
    elif not det:
        label = "random"
    else:
        label = "indeterminate"
    return Classification(label, None, k, flat, det, n_points, reasons)
