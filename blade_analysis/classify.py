"""Motion classification: periodic (period-n), quasi-periodic, chaotic, random or indeterminate.

Pure (no rclpy). The decision combines four independent features (analysis.md §3, §5 item 11),
because each one alone misleads:

* **Poincaré section** — autonomous motion: the successive maxima of the channel (the section
  ẋ = 0, ẍ < 0, parabola-refined); forced motion: stroboscopic samples at a fixed phase of the
  excitation period. :func:`period_count` finds the smallest n with p[k+n] ≈ p[k].
* **Line structure of the PSD** — spectral flatness (Wiener entropy) of the record.
* **0-1 test for chaos** — Gottwald & Melbourne, SIAM J. Appl. Dyn. Syst. 8(1), 2009
  (correlation method, median over 100 random c ∈ (π/5, 4π/5)), on the section points.
  K ≈ 0 regular, K ≈ 1 chaotic — but also ≈ 1 for noise (Hu et al., PRE 72, 056207, 2005).
* **Determinism check** — one-step nearest-neighbour prediction error of the delay-embedded
  section sequence against 19 IAAFT surrogates (Schreiber & Schmitz, PRL 77, 1996), a one-sided
  rank test at α = 0.05: a linear Gaussian (random) process is not rejected, so noise is never
  called chaos.

Rule: period found (n ≤ ``max_period``) on a line spectrum → periodic; else K < 0.2 →
quasi-periodic; K > 0.8 and deterministic → chaotic; not deterministic (and K > 0.5 or a
broadband spectrum) → random; anything else → indeterminate (reported as "aperiodic").
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import signal as sps
from scipy.spatial import cKDTree

from .spectra import SpectrumSettings, power_spectrum, spectral_flatness

__all__ = ["Classification", "poincare_maxima", "stroboscopic", "period_count",
           "zero_one_test", "iaaft_surrogate", "determinism", "classify_motion"]

FloatArray = NDArray[np.float64]

#: Fewest section points the 0-1 and determinism tests are run on.
MIN_SECTION_POINTS = 48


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


def period_count(points: FloatArray, tolerance: float, *, max_period: int = 8) -> int | None:
    """Smallest n ≤ ``max_period`` with |p[k+n] − p[k]| ≤ tolerance for all k (None if none).

    Needs at least 3 n points so that the repetition is seen twice.
    """
    p = np.asarray(points, float)
    for n in range(1, max_period + 1):
        if p.size < 3 * n:
            return None
        if np.max(np.abs(p[n:] - p[:-n])) <= tolerance:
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
                dim: int = 3) -> tuple[bool, float, float]:
    """(deterministic, error of the data, smallest surrogate error).

    Deterministic when the data are predicted better than every one of ``surrogates`` IAAFT
    surrogates (one-sided rank test, α = 1/(surrogates + 1)).
    """
    p = np.asarray(points, float)
    rng = np.random.default_rng(seed)
    e_data = _prediction_error(p, dim)
    e_surr = min(_prediction_error(iaaft_surrogate(p, rng), dim) for _ in range(surrogates))
    return e_data < e_surr, e_data, e_surr


def classify_motion(x: FloatArray, sample_rate: float, *, forcing_period: float | None = None,
                    dominant_frequency: float | None = None, period_tolerance: float = 0.02,
                    max_period: int = 8, flatness_broadband: float = 0.3,
                    settings: SpectrumSettings = SpectrumSettings()) -> Classification:
    """Classify a stationary window of one channel (transients already cut).

    forcing_period : for forced motion, the section is stroboscopic at this period; otherwise
        the successive maxima. period_tolerance : repeat tolerance as a fraction of the
        half peak-to-peak amplitude of x.
    """
    x = np.asarray(x, float)
    f, p = power_spectrum(x, sample_rate, settings)
    flat = spectral_flatness(p)
    scale = 0.5 * (float(np.max(x)) - float(np.min(x)))
    reasons: list[str] = []
    if forcing_period is not None:
        section = stroboscopic(x, sample_rate, forcing_period, phase=0.25)
        kind = "stroboscopic"
    else:
        spacing = 0.5 / dominant_frequency if dominant_frequency else 0.0
        section = poincare_maxima(x, sample_rate, min_distance=spacing)[:, 1]
        kind = "maxima"
    n_points = int(section.size)
    period = period_count(section, period_tolerance * scale, max_period=max_period) \
        if scale > 0 else None
    reasons.append(f"{n_points} {kind} section points; flatness {flat:.3g}")
    if period is not None and flat < flatness_broadband:
        reasons.append(f"section repeats with period {period}")
        return Classification("periodic", period, None, flat, None, n_points, reasons)
    if n_points < MIN_SECTION_POINTS:
        reasons.append(f"too few section points for the 0-1 test (< {MIN_SECTION_POINTS})")
        return Classification("indeterminate", None, None, flat, None, n_points, reasons)
    k = zero_one_test(section)
    det, e_data, e_surr = determinism(section)
    reasons.append(f"0-1 K = {k:.3f}; prediction error {e_data:.3g} vs surrogates ≥ {e_surr:.3g}")
    if k < 0.2:
        label = "quasi-periodic"
    elif k > 0.8 and det:
        label = "chaotic"
    elif not det and (k > 0.5 or flat > flatness_broadband):
        label = "random"
    else:
        label = "indeterminate"
    return Classification(label, None, k, flat, det, n_points, reasons)
