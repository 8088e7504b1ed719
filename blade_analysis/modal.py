"""Modal identification from measured responses (pure; no rclpy).

Free decays (after a pluck or an excitation burst):

* :func:`matrix_pencil` — Hua & Sarkar, IEEE Trans. ASSP 38(5), 1990: total-least-squares
  pencil on the SVD-truncated Hankel matrix; several channels are stacked as block rows (one
  set of poles, one residue per channel).
* :func:`era` — Juang & Pappa, J. Guidance 8(5), 1985 (Ho–Kalman realisation): block Hankel of
  the free decays, SVD, A = Σ^-½ Uᵀ H₁ V Σ^-½; mode shapes from C Ψ.

Output-only (turbulence- or noise-driven response):

* :func:`ssi_cov` — covariance-driven stochastic subspace identification (Peeters & De Roeck,
  Mech. Syst. Signal Process. 13(6), 1999): block Toeplitz of output correlations, SVD,
  shift-invariance of the observability matrix. Written here (≈ 40 lines) rather than taken
  from pyOMA2, whose dependency tree (pandas, pydantic, scikit-learn, openpyxl, requests,
  tqdm) would outweigh the whole analyzer.
* :func:`random_decrement` — Cole (NASA CR-2205, 1973): the average of segments that start at
  up-crossings of a trigger level is a free-decay signature; fit it with :func:`matrix_pencil`.

Single mode, for cross-checks: :func:`log_decrement`, :func:`hilbert_damping`.

Noise is refused before any pole is formed. All orders of one method share one SVD, so the
orders are nested: a pole fitted to noise at order n is still there at n + 2, and on the
stabilisation diagram alone it looks like a stable mode (white noise gave a "mode" stable over
10 orders). So each model first finds its **signal rank** (:func:`signal_rank`): the number of
singular values above the noise floor, by the optimal hard threshold of Gavish & Donoho (IEEE
Trans. Inf. Theory 60(8), 2014) for an unknown noise level, τ = ω(β)·median(σᵢ). Pure noise has
rank 0 and gives no mode. A mode must then be *anchored*: present at the signal rank itself,
where the subspace holds no noise direction, and stable over 3 consecutive orders around it
(Δf/f < 2 %, |Δζ| < max(0.002, 10 % ζ), shape MAC > 0.9 between orders when there are several
channels).
The tolerances are looser than the 1 % / 5 % often quoted: heavily damped, weakly excited modes
such as model II's flap mode at 24 m/s, ζ ≈ 0.14, wander more from order to order.
Uncertainty (free decays): a residual bootstrap at the anchor order gives each mode's standard
error (the larger of it and the scatter over the stable orders); :meth:`Mode.interval` gives
the normal-approximation interval. Its coverage is measured in
tests/unit/blade_analysis/test_mode_intervals.py. Output-only (SSI-cov) modes carry the
scatter over orders only.

Units: seconds, Hz; damping ratios ζ (fraction of critical; negative = growing).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray
from scipy import signal as sps

__all__ = ["Pole", "Mode", "SubspaceModel", "signal_rank", "matrix_pencil", "pencil_model", "era", "era_model", "ssi_cov",
           "ssi_model", "random_decrement",
           "log_decrement", "hilbert_damping", "stabilised_poles", "identify_free_decay",
           "identify_output_only", "mac", "prepare"]

FloatArray = NDArray[np.float64]
ComplexArray = NDArray[np.complex128]


@dataclass(frozen=True)
class Pole:
    """One continuous-time pole λ = −ζω ± iω√(1−ζ²) with its shape over the channels."""

    frequency: float          # damped frequency [Hz]
    damping_ratio: float      # ζ
    shape: ComplexArray       # residue (MP) or C ψ (ERA/SSI) per channel
    order: int = 0            # model order that produced it

    @property
    def eigenvalue(self) -> complex:
        w = 2 * math.pi * self.frequency / math.sqrt(max(1.0 - self.damping_ratio ** 2, 1e-12))
        return complex(-self.damping_ratio * w, 2 * math.pi * self.frequency)


@dataclass(frozen=True)
class Mode:
    """An identified mode: frequency and damping (mean over its stable orders from the anchor
    up) and their standard errors: the larger of the residual bootstrap's standard deviation
    (free decays; ``bootstrap_replicas`` > 0) and the scatter over the stable orders."""

    frequency: float
    damping_ratio: float
    frequency_std: float
    damping_std: float
    shape: ComplexArray
    orders: int                           # number of orders it was stable over
    method: str = ""
    channels: tuple[str, ...] = field(default_factory=tuple)
    bootstrap_replicas: int = 0           # replicas that reproduced it (0: no bootstrap)

    def interval(self, level: float = 0.90) -> tuple[tuple[float, float], tuple[float, float]]:
        """((f_lo, f_hi), (ζ_lo, ζ_hi)): the two-sided ``level`` interval, normal approximation."""
        from scipy.stats import norm

        k = float(norm.ppf(0.5 + level / 2))
        return ((self.frequency - k * self.frequency_std, self.frequency + k * self.frequency_std),
                (self.damping_ratio - k * self.damping_std,
                 self.damping_ratio + k * self.damping_std))

    def as_dict(self) -> dict[str, object]:
        return {"frequency_hz": self.frequency, "damping_ratio": self.damping_ratio,
                "frequency_std_hz": self.frequency_std, "damping_std": self.damping_std,
                "stable_orders": self.orders, "bootstrap_replicas": self.bootstrap_replicas,
                "method": self.method,
                "shape_abs": [float(abs(v)) for v in self.shape],
                "shape_phase_deg": [float(np.degrees(np.angle(v))) for v in self.shape]}


def mac(a: ComplexArray, b: ComplexArray) -> float:
    """Modal assurance criterion |aᴴb|² / (aᴴa bᴴb) ∈ [0, 1]."""
    a, b = np.asarray(a, complex), np.asarray(b, complex)
    den = float(np.real(np.vdot(a, a) * np.vdot(b, b)))
    return float(abs(np.vdot(a, b)) ** 2 / den) if den > 0 else 0.0


def _as_channels(y: FloatArray) -> FloatArray:
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2 or y.shape[0] < 16:
        raise ValueError(f"need (samples, channels) with ≥ 16 samples, got {y.shape}")
    if not np.all(np.isfinite(y)):
        raise ValueError("the record holds NaN or inf samples")
    return y


def prepare(y: FloatArray, sample_rate: float, *, max_frequency: float | None = None,
            oversampling: float = 10.0, detrend: bool = True) -> tuple[FloatArray, float, FloatArray]:
    """Scale each channel to unit RMS, remove its mean, and decimate to ≈ ``oversampling`` ×
    ``max_frequency`` (analysis.md §4: poles crowd z = 1 when oversampled).

    Returns (scaled record, new sample rate, channel scales).
    """
    y = _as_channels(y)
    if detrend:
        y = y - np.mean(y, axis=0)
    scale = np.sqrt(np.mean(y ** 2, axis=0))
    scale = np.where(scale > 0, scale, 1.0)
    y = y / scale
    fs = float(sample_rate)
    if max_frequency is not None and max_frequency > 0:
        factor = int(fs // (oversampling * max_frequency))
        if factor >= 2:
            y = sps.decimate(y, factor, axis=0, ftype="fir", zero_phase=True)
            fs /= factor
    return y, fs, scale


#: Safety factor on the Gavish-Donoho threshold for Hankel matrices, whose entries repeat
#: along the anti-diagonals and are not independent as the threshold assumes: over 100 white
#: noise records of 1 and 4 s (4 channels, decimated as :func:`prepare` does), the largest
#: singular value reached 1.04 (MP) and 1.08 (ERA) times the plain threshold.
HANKEL_NOISE_MARGIN = 1.25


def signal_rank(singular_values: FloatArray, matrix_shape: tuple[int, int], *,
                margin: float = HANKEL_NOISE_MARGIN) -> int:
    """Number of singular values above the noise floor: the optimal hard threshold of Gavish &
    Donoho (2014) for an unknown noise level, τ = ω(β)·median(σ), β = m/n ≤ 1,
    ω(β) ≈ 0.56β³ − 0.95β² + 1.82β + 1.43, times ``margin``.

    White noise of any level gives 0; each damped oscillation in the data adds 2 (a remaining
    mean adds 1). Valid while the signal rank is small against min(m, n), as in the Hankel
    models here (a few tens of components against hundreds of rows).
    """
    s = np.asarray(singular_values, float)
    m, n = sorted(matrix_shape)
    if s.size == 0 or m == 0:
        return 0
    beta = m / n
    omega = 0.56 * beta ** 3 - 0.95 * beta ** 2 + 1.82 * beta + 1.43
    return int(np.count_nonzero(s > margin * omega * np.median(s)))


class SubspaceModel:
    """The poles of one record at any model order, from one subspace decomposition (MP, ERA or
    SSI-cov), with the record's signal rank (:func:`signal_rank`)."""

    def __init__(self, poles_at: Callable[[int], list[Pole]], singular_values: FloatArray,
                 matrix_shape: tuple[int, int], max_order: int,
                 noise_floor: float | None = None,
                 eigenvalues_at: Callable[[int], ComplexArray] | None = None) -> None:
        self._poles_at = poles_at
        self.eigenvalues_at = eigenvalues_at     # every discrete eigenvalue z at an order
        self.singular_values = np.asarray(singular_values, float)
        self.matrix_shape = matrix_shape
        self.max_order = int(max_order)
        self.signal_rank = signal_rank(self.singular_values, matrix_shape) \
            if noise_floor is None else int(np.count_nonzero(self.singular_values > noise_floor))

    def __call__(self, order: int) -> list[Pole]:
        return self._poles_at(order)


def _poles_from_z(z: ComplexArray, shapes: ComplexArray, sample_rate: float, order: int,
                  fmax: float) -> list[Pole]:
    out = []
    for i, zi in enumerate(z):
        if zi == 0 or zi.imag <= 0:
            continue
        lam = np.log(zi) * sample_rate
        w = abs(lam)
        f = lam.imag / (2 * math.pi)
        if not (0 < f < fmax) or w == 0:
            continue
        out.append(Pole(float(f), float(-lam.real / w), shapes[:, i], order))
    return sorted(out, key=lambda p: p.frequency)


def pencil_model(y: FloatArray, sample_rate: float, *, pencil: int | None = None,
                 max_pencil: int = 200, gram: bool = False) -> SubspaceModel:
    """Matrix pencil (Hua & Sarkar 1990) with one SVD shared by every model order.

    y : (K,) or (K, channels) free decay, channels stacked as block rows of the Hankel matrix;
    pencil : L (default min(K/3, ``max_pencil``)). The returned function gives the poles for a
    model order (number of complex exponentials, 2 per oscillatory mode); shapes are the
    complex amplitudes per channel (least squares on the Vandermonde matrix).
    gram : the right singular vectors from the eigenvectors of HᵀH (3× faster here; the
    condition number squares, harmless for the dominant directions the poles come from): for
    the bootstrap replicas.
    """
    y = _as_channels(y)
    k, channels = y.shape
    L = pencil or min(k // 3, max_pencil)
    hankel = np.vstack([np.lib.stride_tricks.sliding_window_view(y[:, c], L + 1)
                        for c in range(channels)])
    # (the Hankel is tall: its right singular vectors and values are those of the R of its QR,
    # without forming the tall left factor)
    if gram:
        w, vecs = np.linalg.eigh(hankel.T @ hankel)
        sv, vh = np.sqrt(np.maximum(w[::-1], 0.0)), vecs[:, ::-1].T
    else:
        _, sv, vh = np.linalg.svd(np.linalg.qr(hankel, mode="r"), full_matrices=False)

    def eigenvalues(order: int) -> ComplexArray:
        v = vh[:min(order, L - 1)].conj().T             # (L+1, order)
        return np.linalg.eigvals(np.linalg.pinv(v[:-1]) @ v[1:])

    def poles(order: int) -> list[Pole]:
        order = min(order, L - 1)
        z = eigenvalues(order)
        amp, _ = exponential_fit(y, z)
        return _poles_from_z(z, amp.T, sample_rate, order, sample_rate / 2)

    return SubspaceModel(poles, sv, hankel.shape, L - 1, eigenvalues_at=eigenvalues)


def exponential_fit(y: FloatArray, z: ComplexArray) -> tuple[ComplexArray, FloatArray]:
    """(amplitudes (len(z), channels), fitted record (K, channels)): least squares of
    y_k = Σ a_i z_i^k over the record.

    Vandermonde columns z^k are each scaled by their largest magnitude, so that growing
    (spurious or fluttering) poles neither overflow nor swamp the least squares.
    """
    y = _as_channels(y)
    steps = np.arange(y.shape[0])
    logz = np.log(np.where(z == 0, 1e-300, z))
    shift = np.maximum(logz.real, 0.0) * (y.shape[0] - 1)
    vander = np.exp(np.outer(steps, logz) - shift[None, :])      # (K, order)
    coef, *_ = np.linalg.lstsq(vander, y.astype(complex), rcond=None)
    return coef * np.exp(-shift)[:, None], np.real(vander @ coef)


def matrix_pencil(y: FloatArray, sample_rate: float, order: int, *,
                  pencil: int | None = None) -> list[Pole]:
    """Poles of a sum of damped exponentials at one model order (see :func:`pencil_model`)."""
    return pencil_model(y, sample_rate, pencil=pencil)(order)


def era_model(y: FloatArray, sample_rate: float, *, rows: int | None = None,
              max_rows: int = 200) -> SubspaceModel:
    """Eigensystem realisation (Juang & Pappa 1985) with one SVD shared by every order.

    Each channel's free decay is one output of a single impulse: block Hankel H₀ of ``rows``
    block rows (default min(K/3, ``max_rows``)) and K − rows − 1 columns, H₁ shifted by one
    sample; A = Σ^-½ Uᵀ H₁ V Σ^-½, C = first block row of U Σ^½, shapes C ψ.
    """
    y = _as_channels(y)
    k, channels = y.shape
    r = rows or min(k // 3, max_rows)
    cols = k - r - 1
    blocks = np.stack([np.lib.stride_tricks.sliding_window_view(y[:, c], cols + 1)[:r]
                       for c in range(channels)], axis=1)           # (r, channels, cols+1)
    h = blocks.reshape(r * channels, cols + 1)
    h0, h1 = h[:, :-1], h[:, 1:]
    u, s, vh = np.linalg.svd(h0, full_matrices=False)

    def state_matrix(order: int) -> tuple[FloatArray, FloatArray]:
        order = min(order, s.size)
        uu, ss, vv = u[:, :order], s[:order], vh[:order]
        root = 1.0 / np.sqrt(ss)
        return (root[:, None] * (uu.T @ h1 @ vv.T)) * root[None, :], \
            uu[:channels] * np.sqrt(ss)[None, :]

    def poles(order: int) -> list[Pole]:
        a, c = state_matrix(order)
        z, psi = np.linalg.eig(a)
        return _poles_from_z(z, c @ psi, sample_rate, min(order, s.size), sample_rate / 2)

    return SubspaceModel(poles, s, h0.shape, s.size,
                         eigenvalues_at=lambda order: np.linalg.eigvals(state_matrix(order)[0]))


def era(y: FloatArray, sample_rate: float, order: int, *, rows: int | None = None) -> list[Pole]:
    """Poles and mode shapes at one model order (see :func:`era_model`)."""
    return era_model(y, sample_rate, rows=rows)(order)


def ssi_model(y: FloatArray, sample_rate: float, *, lags: int = 40) -> SubspaceModel:
    """Output-only poles by covariance-driven SSI (Peeters & De Roeck 1999), one SVD for all
    orders.

    R_i = E[y_{k+i} y_kᵀ] for i ≤ 2·lags (by FFT); the block Toeplitz T₁ (lags × lags blocks
    of R_{lags+i−j}) factors as O Γ; A = O↑⁺ O↓, C = first block row of O.
    """
    y = _as_channels(y)
    y = y - np.mean(y, axis=0)
    k, channels = y.shape
    n = 2 * lags + 1
    nfft = 1 << (k + n - 1).bit_length()

    def block_toeplitz(record: FloatArray) -> FloatArray:
        spec = np.fft.rfft(record, nfft, axis=0)
        corr = np.fft.irfft(spec[:, :, None] * spec[:, None, :].conj(), nfft, axis=0)[:n] / k
        return np.block([[corr[lags + i - j] for j in range(lags)] for i in range(lags)])

    toeplitz = block_toeplitz(y)
    u, s, _ = np.linalg.svd(toeplitz)
    # noise floor: a permutation test. The same record shuffled in time (each channel on its
    # own) is white noise of the same length and variances; the correlations it shows are
    # estimation noise only. (The median-based threshold of :func:`signal_rank` does not hold
    # for a Toeplitz of estimated correlations: on 1-s white noise records it is exceeded by
    # up to 1.9 times.) Seeded: the same record gives the same floor.
    rng = np.random.default_rng(SSI_NULL_SEED)
    floor = max(float(np.linalg.svd(block_toeplitz(rng.permuted(y, axis=0)), compute_uv=False)[0])
                for _ in range(SSI_NULL_DRAWS)) * SSI_NOISE_MARGIN

    def poles(order: int) -> list[Pole]:
        obs = u[:, :order] * np.sqrt(s[:order])[None, :]
        a = np.linalg.pinv(obs[:-channels]) @ obs[channels:]
        z, psi = np.linalg.eig(a)
        return _poles_from_z(z, obs[:channels] @ psi, sample_rate, order, sample_rate / 2)

    return SubspaceModel(poles, s, toeplitz.shape, s.size - channels, noise_floor=floor)


#: SSI-cov noise floor: the largest singular value over ``SSI_NULL_DRAWS`` time-shuffled copies
#: of the record, times ``SSI_NOISE_MARGIN``
SSI_NULL_DRAWS = 5
SSI_NOISE_MARGIN = 1.5
SSI_NULL_SEED = 15


def ssi_cov(y: FloatArray, sample_rate: float, order: int, *, lags: int = 40) -> list[Pole]:
    """SSI-cov poles at one model order (see :func:`ssi_model`)."""
    return ssi_model(y, sample_rate, lags=lags)(order)


def random_decrement(x: FloatArray, sample_rate: float, segment: float, *,
                     level: float = 1.0, others: FloatArray | None = None) -> tuple[FloatArray, int]:
    """(signature, triggers): the mean of segments of ``segment`` seconds that start where x
    crosses ``level`` × σ upwards (Cole 1973). ``others`` (K, C) are averaged on the same
    triggers (cross signatures); the result is then (samples, 1 + C).
    """
    x = np.asarray(x, dtype=float) - np.mean(x)
    n = int(round(segment * sample_rate))
    thr = level * np.std(x)
    starts = np.flatnonzero((x[:-1] < thr) & (x[1:] >= thr)) + 1
    starts = starts[starts + n <= x.size]
    if starts.size == 0:
        raise ValueError("no trigger crossings: record too short or level too high")
    data = x[:, None] if others is None else np.column_stack([x, np.asarray(others, float)])
    index = starts[:, None] + np.arange(n)[None, :]
    signature = data[index].mean(axis=0)
    return (signature[:, 0] if others is None else signature), int(starts.size)


def log_decrement(x: FloatArray, sample_rate: float) -> tuple[float, float]:
    """(f [Hz], ζ) of a single-mode decay from a line fit of ln|peak| against time."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    peaks, _ = sps.find_peaks(x)
    peaks = peaks[x[peaks] > 0]
    if peaks.size < 3:
        raise ValueError("fewer than 3 positive peaks")
    t = peaks / sample_rate
    slope = np.polyfit(t, np.log(x[peaks]), 1)[0]
    fd = (peaks.size - 1) / (t[-1] - t[0])
    wd = 2 * math.pi * fd
    zeta = -slope / math.hypot(slope, wd)
    return float(fd), float(zeta)


def hilbert_damping(x: FloatArray, sample_rate: float, *, trim: float = 0.1) -> tuple[float, float]:
    """(f, ζ) from the Hilbert envelope slope and the instantaneous frequency, ends trimmed."""
    x = np.asarray(x, dtype=float) - np.mean(x)
    analytic = sps.hilbert(x)
    n = x.size
    sel = slice(int(trim * n), int((1 - trim) * n))
    t = np.arange(n)[sel] / sample_rate
    slope = np.polyfit(t, np.log(np.abs(analytic[sel])), 1)[0]
    phase = np.unwrap(np.angle(analytic))[sel]
    wd = np.polyfit(t, phase, 1)[0]
    return float(wd / (2 * math.pi)), float(-slope / math.hypot(slope, wd))


def stabilised_poles(identify: Callable[[int], list[Pole]], orders: Sequence[int], *,
                     freq_tol: float = 0.02, damping_tol: float = 0.10,
                     damping_abs_tol: float = 0.002, min_stable: int | None = None,
                     damping_range: tuple[float, float] = (-0.3, 0.6),
                     method: str = "", channels: Sequence[str] = (),
                     anchor: int | None = None, mac_tol: float = 0.0,
                     bandwidth_tol: float = 0.0) -> list[Mode]:
    """Modes that recur over at least ``min_stable`` consecutive orders (stabilisation diagram).

    A pole at order n is stable when a pole at the previous order lies within Δf/f <
    max(``freq_tol``, ``bandwidth_tol`` · ζ) (a heavily damped mode's frequency is as uncertain
    as its half-power bandwidth 2ζf is wide) and |Δζ| < max(``damping_abs_tol``, ``damping_tol``·|ζ|) and, with several
    channels, its shape has MAC > ``mac_tol`` with the previous one. Chains of stable poles are
    clustered by frequency; each cluster gives the mean and the standard deviation.
    ``min_stable`` defaults to half the orders tried (at least 3). ``anchor``: only chains
    holding a pole of that order count (the signal rank: a pole there is the signal's, one
    that first appears above it is fitted to noise).
    """
    orders = list(orders)
    if min_stable is None:
        min_stable = max(3, len(orders) // 2)
    diagram = [(n, [p for p in identify(n) if damping_range[0] < p.damping_ratio < damping_range[1]])
               for n in orders]
    chains: list[list[Pole]] = []
    open_chains: list[list[Pole]] = []
    for _, poles in diagram:
        next_open: list[list[Pole]] = []
        used: set[int] = set()
        for chain in open_chains:
            last = chain[-1]
            best, best_df = None, math.inf
            for j, p in enumerate(poles):
                if j in used:
                    continue
                df = abs(p.frequency - last.frequency) / last.frequency
                dz = abs(p.damping_ratio - last.damping_ratio)
                if df < max(freq_tol, bandwidth_tol * abs(last.damping_ratio)) and dz < max(damping_abs_tol, damping_tol * abs(last.damping_ratio)) \
                        and df < best_df and (mac_tol <= 0 or p.shape.size < 2
                                              or mac(p.shape, last.shape) > mac_tol):
                    best, best_df = j, df
            if best is not None:
                used.add(best)
                chain.append(poles[best])
                next_open.append(chain)
            else:
                chains.append(chain)
        for j, p in enumerate(poles):
            if j not in used:
                next_open.append([p])
        open_chains = next_open
    chains.extend(open_chains)
    modes = []
    for chain in chains:
        if len(chain) < min_stable or anchor is not None and \
                all(p.order != anchor for p in chain):
            continue
        f = np.array([p.frequency for p in chain])
        z = np.array([p.damping_ratio for p in chain])
        # the estimate: the mean over the chain; with an anchor, over its orders from the
        # anchor up (the whole signal subspace; lower orders miss weak components, and orders
        # a little above the signal rank average the noise down, as in Hua & Sarkar's pencil)
        full = [p for p in chain if anchor is None or p.order >= anchor]
        shape = full[-1].shape
        k = int(np.argmax(np.abs(shape)))
        shape = shape * np.exp(-1j * np.angle(shape[k])) / max(abs(shape[k]), 1e-300)
        modes.append(Mode(float(np.mean([p.frequency for p in full])),
                          float(np.mean([p.damping_ratio for p in full])),
                          float(np.std(f, ddof=1)), float(np.std(z, ddof=1)), shape, len(chain),
                          method, tuple(channels)))
    if anchor is not None:
        # each chain began at a distinct pole of the signal subspace: two close modes (a
        # flutter coalescence: model II at 25 m/s has 13.7 Hz ζ 0.22 beside 14.0 Hz ζ 0.03)
        # are both kept
        return sorted(modes, key=lambda m: m.frequency)
    # one mode per frequency cluster: keep the longest chain
    modes.sort(key=lambda m: -m.orders)
    kept: list[Mode] = []
    for m in modes:
        if all(abs(m.frequency - k.frequency) > freq_tol * 2 * k.frequency for k in kept):
            kept.append(m)
    return sorted(kept, key=lambda m: m.frequency)


def identify_free_decay(y: FloatArray, sample_rate: float, *, method: str = "mp",
                        max_frequency: float = 40.0, max_order: int = 24,
                        channels: Sequence[str] = (), oversampling: float = 8.0,
                        bootstrap: int = 20) -> list[Mode]:
    """Modes of a free decay by MP or ERA, anchored at the signal rank (at most ``max_order``),
    with standard errors from ``bootstrap`` residual-bootstrap replicas (0: the scatter over
    the stable orders only).

    The record is centred, scaled per channel and decimated to ≈ ``oversampling`` ×
    ``max_frequency``; shapes are returned in the original channel units.
    """
    yp, fs, scale = prepare(y, sample_rate, max_frequency=max_frequency,
                            oversampling=oversampling)
    if method not in ("mp", "era"):
        raise ValueError(f"method={method!r}: choose 'mp' (matrix pencil) or 'era'")
    model = pencil_model(yp, fs) if method == "mp" else era_model(yp, fs)
    modes = [m for m in _anchored_modes(model, max_order, method=method, channels=channels)
             if m.frequency <= max_frequency]
    if modes and bootstrap > 0:
        modes = _bootstrapped(yp, model, modes, lambda r: pencil_model(r, fs, gram=True),
                              bootstrap)
    return [_rescale(m, scale) for m in modes]


#: Seed of the residual bootstrap (the same record gives the same intervals, live and offline)
BOOTSTRAP_SEED = 15


def _bootstrapped(y: FloatArray, model: SubspaceModel, modes: list[Mode],
                  make: Callable[[FloatArray], SubspaceModel], replicas: int) -> list[Mode]:
    """The modes with standard errors from a residual bootstrap (Efron & Tibshirani 1993,
    §9.5): the record is refitted by the exponentials of the anchor order; each replica adds
    the residual back circularly shifted (its spectrum kept) and with a random sign, and is
    identified again at the same order, by matrix pencil whichever method gave the modes (ERA
    replicas would cost 10× more; both are subspace estimators of the same poles). A mode's
    standard error is the larger of the replicas' standard deviation and the scatter over the
    stable orders."""
    order = min(model.signal_rank, model.max_order)
    if model.eigenvalues_at is None or order < 2:
        return modes
    _, fitted = exponential_fit(y, model.eigenvalues_at(order))
    residual = y - fitted
    rng = np.random.default_rng(BOOTSTRAP_SEED)
    draws: list[list[tuple[float, float]]] = [[] for _ in modes]
    for _ in range(replicas):
        shifted = np.roll(residual, int(rng.integers(residual.shape[0])), axis=0)
        poles = make(fitted + float(rng.choice([-1.0, 1.0])) * shifted)(order)
        for i, m in enumerate(modes):
            near = min(poles, key=lambda p: abs(p.frequency - m.frequency), default=None)
            if near is not None and abs(near.frequency / m.frequency - 1) < 0.02:
                draws[i].append((near.frequency, near.damping_ratio))
    out = []
    for m, d in zip(modes, draws):
        if len(d) >= 2:
            f, z = np.array(d).T
            m = Mode(m.frequency, m.damping_ratio, max(m.frequency_std, float(np.std(f, ddof=1))),
                     max(m.damping_std, float(np.std(z, ddof=1))), m.shape, m.orders, m.method,
                     m.channels, bootstrap_replicas=len(d))
        out.append(m)
    return out


#: orders tried around the anchor r: r − 2·ORDERS_AROUND, …, r, …, r + 2·ORDERS_AROUND
ORDERS_AROUND = 3


def _anchored_modes(model: SubspaceModel, max_order: int, *, method: str,
                    channels: Sequence[str], damping_tol: float = 0.10,
                    bandwidth_tol: float = 0.0) -> list[Mode]:
    """Modes present at the anchor order r = min(signal rank, ``max_order``) and stable over
    at least 3 consecutive orders of r − 6, …, r + 6 (step 2) that include r: none when the
    record is noise (signal rank < 2).

    Below r every direction of the subspace is signal: a heavily damped mode that wanders once
    weak components join above r is confirmed there. Above r a weak mode that needs all of the
    signal subspace is confirmed. A noise pole appears only above the signal rank, never at r.
    """
    rank = min(model.signal_rank, max_order, model.max_order)
    if rank < 2:
        return []
    orders = [n for n in range(rank - 2 * ORDERS_AROUND, rank + 2 * ORDERS_AROUND + 1, 2)
              if 2 <= n <= model.max_order]
    return stabilised_poles(model, orders, min_stable=min(3, len(orders)), anchor=rank,
                            mac_tol=0.9, method=method, channels=channels,
                            damping_tol=damping_tol, bandwidth_tol=bandwidth_tol)


def identify_output_only(y: FloatArray, sample_rate: float, *, max_frequency: float = 40.0,
                         max_order: int = 24, lags: int | None = None,
                         channels: Sequence[str] = (), oversampling: float = 8.0) -> list[Mode]:
    """Stabilised modes of a noise-driven response by SSI-cov over orders 4, 6, …"""
    yp, fs, scale = prepare(y, sample_rate, max_frequency=max_frequency,
                            oversampling=oversampling)
    nlags = lags or max(max_order, int(round(fs / max(max_frequency, 1e-9) * 4)))
    modes = _anchored_modes(ssi_model(yp, fs, lags=nlags), max_order, method="ssi-cov",
                            channels=channels, damping_tol=SSI_DAMPING_TOL,
                            bandwidth_tol=SSI_BANDWIDTH_TOL)
    return [_rescale(m, scale) for m in modes if m.frequency <= max_frequency]


#: Order-to-order damping tolerance of the SSI-cov stabilisation, relative: a random response's
#: heavily damped modes scatter more from order to order than a free decay's (model II's
#: critical mode at 23 m/s, ζ ≈ 0.10: 0.086 → 0.104 from order 9 to 11), and 10 % broke its
#: chain in 3 of 4 records of 120 s; the signal-rank anchor, not this tolerance, keeps noise out
#: (tests/unit/blade_analysis/test_phantom_modes.py).
SSI_DAMPING_TOL = 0.3
#: … and its frequency as far as half its damping ratio (relative): 16.01 → 15.69 Hz at ζ 0.1.
SSI_BANDWIDTH_TOL = 0.5


def _rescale(m: Mode, scale: FloatArray) -> Mode:
    shape = m.shape * scale
    return Mode(m.frequency, m.damping_ratio, m.frequency_std, m.damping_std, shape, m.orders,
                m.method, m.channels, m.bootstrap_replicas)
