"""Model updating: fit uncertain blade parameters to scalar targets, with held-out checks.

A **calibration file** (YAML, msg_docs/calibration_file.md) names the blade, the parameters to
fit (any blade-file field, with bounds and an optional Gaussian prior), the targets it is fitted
to and the held-out targets it must then predict. Each target is a model result with its value,
its uncertainty σ and its source:

* ``flutter_speed`` [m/s], ``flutter_frequency`` [Hz] — the linear flutter boundary
  (:func:`blade_sim.stability.flutter_search` over ``speeds``, about the static equilibrium);
* ``mode_frequency`` [Hz] — the frequency of the lowest mode labelled ``mode`` (``"torsion
  1"``, ``"flap 1"``, …; labelled by kinetic energy as in the flutter search) at ``airspeed``;
* ``static_tip_twist`` [deg] — the static elastic tip twist at ``airspeed`` and θ₀;
* ``stall_lco_onset`` and ``divergence_speed`` [m/s] — the first airspeed of a sustained
  oscillation (or of a divergence, where none comes first), and the first that passes the rig's
  divergence limits, in time integration from
  the static equilibrium plucked by ``initial_root_pitch_deg`` (stall on; validation.md §3):
  a sweep over the target's ``speeds`` (one compiled ensemble), refined by bisection between
  grid points to 1/32 of the grid step. These are piecewise constant in the parameters, so a
  calibration with them differentiates with steps of 2 % of each parameter's range.

* ``psd_peak_frequency`` [Hz] and ``lco_amplitude`` (deg for ``root_pitch`` and ``tip_twist``,
  the channel's SI unit otherwise) — **record targets**: features of one measured channel
  after ``settle`` s of a ``duration`` s run at ``airspeed`` from the undeformed blade plucked
  by ``initial_root_pitch_deg``, optionally driven by the cam (``cam_amplitude_deg``,
  ``cam_frequency_hz``): the dominant peak of the analyzer's Welch spectrum in ``band_hz``
  (:func:`blade_analysis.spectra.dominant_peak`), and half the mean peak-to-peak of the
  analyzer's peak statistics (:func:`blade_analysis.lco.peak_bounds`). With ``bag: PATH`` the
  target's value is *measured*: the same feature of the same channel of a recorded rosbag2 bag
  (``/blade/measurements``, optionally within ``window_s``), computed by the same functions at
  the bag's sample rate, which the model run then uses too (a frequency-domain fit of a
  recorded test, feature by feature);
* ``psd_level`` (log₁₀ PSD at ``frequency_hz``) and ``sample`` (the channel at ``time_s``):
  one point of a record. The expanding bag targets ``spectrum`` and ``time_history`` turn into
  one of these per line of the bag's spectrum or per sample of its time history
  (:data:`EXPANDING`), so a whole recorded channel is fitted in the frequency or time domain.

Besides blade-file fields, the parameters may be those of the parametric static polar
(:mod:`blade_sim.polar_fit`): ``polar.stall_angle_deg``, ``polar.stall_width_deg`` and
``polar.lift_drop``; the polar table and ``airfoil.stall_angle`` are then regenerated.

A target may carry its own ``overrides`` (e.g. ``discretisation.modes: 3``: the paper's
three-mode result), ``setting_angle_deg``, ``stall`` and ``geometric_nonlinearity``.

The fit is weighted least squares (``scipy.optimize.least_squares``, trust-region reflective
within the bounds) on r = (model − target)/σ and, for parameters with a prior, (p − μ)/s; it
starts from the parameters' initial values and from ``starts`` Sobol points in the bounds (the
problem can be multimodal), and keeps the lowest cost. The covariance of the fitted parameters
is (JᵀJ)⁻¹ of the normalised residuals at the optimum (a linearisation: the 90 % intervals are
±1.645 σ); their correlation matrix and the condition number of JᵀJ say what the targets can
identify. Held-out targets are predicted at the optimum with the linearised uncertainty
J_h (JᵀJ)⁻¹ J_hᵀ, and their errors are reported: a calibration that only fits what it was
given is not evidence.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from blade_sim.errors import BladeSimError
from blade_tunnel.errors import BladeTunnelError

__all__ = ["CalibrationError", "Parameter", "Target", "CalibrationSpec", "load_calibration",
           "calibration_from_dict", "evaluate", "calibrate", "record_feature", "QUANTITIES"]

QUANTITIES = ("flutter_speed", "flutter_frequency", "mode_frequency", "static_tip_twist",
              "stall_lco_onset", "divergence_speed", "psd_peak_frequency", "lco_amplitude",
              "psd_level", "sample")
#: Targets measured on one simulated (or recorded) channel.
RECORD_QUANTITIES = ("psd_peak_frequency", "lco_amplitude", "psd_level", "sample")
#: Bag targets that expand into one record target per point: a whole spectrum (``psd_level`` at
#: the bag's Welch bins) or a time history (``sample`` at the bag's samples).
EXPANDING = {"spectrum": "psd_level", "time_history": "sample"}
#: Most points an expanding target may give.
MAX_POINTS = 1000
#: Channels whose LCO amplitude is given in degrees.
ANGLE_CHANNELS = ("root_pitch", "tip_twist")
#: Relative differencing step of a calibration with record targets (finite records).
RECORD_DIFF_STEP = 1e-3
#: Targets from time integration over a speed grid (piecewise constant in the parameters).
SWEEP_QUANTITIES = ("stall_lco_onset", "divergence_speed")
#: Parameters of the parametric polar (blade_sim.polar_fit), with their defaults.
POLAR_PARAMETERS = ("polar.stall_angle_deg", "polar.stall_width_deg", "polar.lift_drop")
#: Relative differencing step of a calibration with sweep targets.
SWEEP_DIFF_STEP = 0.02
Z90 = 1.6448536269514722
#: Condition number of JᵀJ above which the fit does not identify its parameters.
IDENTIFIABLE_CONDITION = 1e8


class CalibrationError(BladeTunnelError):
    """A calibration file is invalid, or the model cannot be evaluated; the message says why."""


@dataclass(frozen=True)
class Parameter:
    name: str                      # a dotted blade-file field
    lower: float
    upper: float
    initial: float
    prior: tuple[float, float] | None = None     # (mean, std)


@dataclass(frozen=True)
class Target:
    quantity: str
    value: float
    sigma: float
    source: str = ""
    mode: str = ""
    airspeed: float = 0.0
    setting_angle_deg: float = 0.0
    stall: bool = False
    geometric_nonlinearity: bool = True
    overrides: dict[str, Any] = field(default_factory=dict)
    speeds: tuple[float, ...] = ()               # the sweep grid of a sweep quantity
    initial_root_pitch_deg: float = 1.0
    # record targets
    channel: str = "root_pitch"
    duration: float = 8.0                        # s of the model run
    settle: float = 4.0                          # s discarded before the features
    band_hz: tuple[float, float] = (0.5, 100.0)  # where the spectral peak is sought
    cam_amplitude_deg: float = 0.0
    cam_frequency_hz: float = 0.0
    sample_rate: float = 1000.0                  # of the model run (a bag's own rate)
    bag: str = ""                                # the measured value's bag, if any
    frequency_hz: float = 0.0                    # of a psd_level
    time_s: float = 0.0                          # of a sample (model time, ≥ settle)

    @property
    def label(self) -> str:
        where = f" {self.mode}" if self.mode else ""
        at = f" at {self.airspeed:g} m/s" if self.quantity in ("mode_frequency",
                                                             "static_tip_twist") else ""
        if self.quantity in SWEEP_QUANTITIES:
            at = (f", θ₀ = {self.setting_angle_deg:g}°, type "
                  f"{1 if self.geometric_nonlinearity else 0}")
        if self.quantity in RECORD_QUANTITIES:
            cam = (f", cam {self.cam_amplitude_deg:g}° at {self.cam_frequency_hz:g} Hz"
                   if self.cam_amplitude_deg else "")
            at = (f" of {self.channel} at {self.airspeed:g} m/s, θ₀ = "
                  f"{self.setting_angle_deg:g}°, φ_r(0) = {self.initial_root_pitch_deg:g}°{cam}")
            if self.quantity == "psd_level":
                at = f" (log₁₀) at {self.frequency_hz:.2f} Hz" + at
            elif self.quantity == "sample":
                at = f" at t = {self.time_s:.3f} s" + at
        extra = f" ({', '.join(f'{k}={v}' for k, v in self.overrides.items())})" \
            if self.overrides else ""
        return f"{self.quantity}{where}{at}{extra}"


@dataclass(frozen=True)
class CalibrationSpec:
    name: str
    blade: str
    overrides: dict[str, Any]
    parameters: tuple[Parameter, ...]
    targets: tuple[Target, ...]
    held_out: tuple[Target, ...]
    speeds: tuple[float, ...] = tuple(np.arange(5.0, 60.0, 1.0))
    starts: int = 4
    seed: int = 0


def _num(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise CalibrationError(f"{where}: a finite number, got {value!r}")
    return float(value)


RECORD_KEYS = {"channel", "duration", "settle", "band_hz", "cam_amplitude_deg",
               "cam_frequency_hz", "bag", "window_s", "frequency_hz", "time_s", "points"}


def _targets(data: Any, where: str, base_dir: Path | None = None) -> list[Target]:
    """One entry of ``targets`` / ``held_out``: one target, or, for an expanding bag target
    (:data:`EXPANDING`), one per point of the bag's spectrum or time history."""
    if not isinstance(data, Mapping) or data.get("quantity") not in EXPANDING:
        return [_target(data, where, base_dir)]
    if "bag" not in data or "value" in data:
        raise CalibrationError(f"{where}: {data['quantity']} is measured from a bag: give bag, "
                               "not value")
    if set(data) & {"frequency_hz", "time_s"}:
        raise CalibrationError(f"{where}: {data['quantity']} chooses its own points")
    points = data.get("points", 32 if data["quantity"] == "spectrum" else 64)
    if isinstance(points, bool) or not isinstance(points, int) or not 2 <= points <= MAX_POINTS:
        raise CalibrationError(f"{where}.points: an integer 2 … {MAX_POINTS}, got {points!r}")
    each = EXPANDING[data["quantity"]]
    base = {k: v for k, v in data.items() if k != "points"}
    record, bag = _record_fields(data, where, base_dir)
    x, rate = _bag_window(bag, record["channel"], where)
    if each == "psd_level":
        from blade_analysis.spectra import power_spectrum

        freq, _psd = power_spectrum(x - x.mean(), rate)
        low, high = record["band_hz"]
        bins = np.flatnonzero((freq >= low) & (freq <= high) & (freq > 0))
        if bins.size < 2:
            raise CalibrationError(f"{where}.band_hz: fewer than two spectral lines of the bag "
                                   f"in {low:g}-{high:g} Hz")
        chosen = np.unique(bins[np.round(np.linspace(0, bins.size - 1,
                                                     min(points, bins.size))).astype(int)])
        keys = [{"frequency_hz": float(freq[k])} for k in chosen]
    else:
        length = min(x.size, int(round((record["duration"] - record["settle"]) * rate)) + 1)
        chosen = np.unique(np.round(np.linspace(0, length - 1, min(points, length))).astype(int))
        keys = [{"time_s": record["settle"] + float(j) / rate} for j in chosen]
    return [_target({**base, **key, "quantity": each}, f"{where}[{i}]", base_dir,
                    measured=(x, rate)) for i, key in enumerate(keys)]


def _target(data: Any, where: str, base_dir: Path | None = None,
            measured: tuple[np.ndarray, float] | None = None) -> Target:
    if not isinstance(data, Mapping):
        raise CalibrationError(f"{where}: a mapping")
    known = {"quantity", "value", "sigma", "source", "mode", "airspeed", "setting_angle_deg",
             "stall", "geometric_nonlinearity", "overrides", "speeds", "initial_root_pitch_deg",
             *RECORD_KEYS}
    if set(data) - known:
        raise CalibrationError(f"{where}: unknown keys {sorted(set(data) - known)}")
    quantity = data.get("quantity")
    if quantity not in QUANTITIES:
        raise CalibrationError(f"{where}.quantity: one of {(*QUANTITIES, *EXPANDING)}, "
                               f"got {quantity!r}")
    if "points" in data:
        raise CalibrationError(f"{where}.points: only for {tuple(EXPANDING)}")
    sigma = _num(data.get("sigma"), f"{where}.sigma")
    if sigma <= 0:
        raise CalibrationError(f"{where}.sigma: must be > 0")
    if quantity == "mode_frequency" and not data.get("mode"):
        raise CalibrationError(f"{where}: mode_frequency needs a mode label, e.g. 'torsion 1'")
    grid: tuple[float, ...] = ()
    if quantity in SWEEP_QUANTITIES:
        speeds = data.get("speeds")
        if not isinstance(speeds, Mapping) or set(speeds) != {"start", "stop", "step"}:
            raise CalibrationError(f"{where}: {quantity} needs speeds: {{start, stop, step}}")
        start, stop, step = (_num(speeds[k], f"{where}.speeds.{k}") for k in ("start", "stop", "step"))
        if not (0 < start < stop and step > 0 and (stop - start) / step <= 400):
            raise CalibrationError(f"{where}.speeds: 0 < start < stop, step > 0, ≤ 400 points")
        grid = tuple(float(u) for u in np.arange(start, stop + 0.5 * step, step))
    record: dict[str, Any] = {}
    bag = None
    if quantity in RECORD_QUANTITIES:
        record, bag = _record_fields(data, where, base_dir)
        if quantity == "psd_level":
            record["frequency_hz"] = _num(data.get("frequency_hz"), f"{where}.frequency_hz")
            if record["frequency_hz"] <= 0.0:
                raise CalibrationError(f"{where}.frequency_hz: > 0")
        if quantity == "sample":
            record["time_s"] = _num(data.get("time_s"), f"{where}.time_s")
            if not record["settle"] <= record["time_s"] <= record["duration"]:
                raise CalibrationError(f"{where}.time_s: within settle … duration")
        if bag is not None:
            if "value" in data:
                raise CalibrationError(f"{where}: give a value or a bag to measure it from, "
                                       "not both")
            x, rate = measured if measured is not None else _bag_window(bag, record["channel"],
                                                                          where)
            record.update(bag=bag.name, sample_rate=rate)
            data = {**data, "value": 0.0, "source": data.get("source") or f"bag {bag.name}"}
    elif set(data) & RECORD_KEYS:
        raise CalibrationError(f"{where}: {sorted(set(data) & RECORD_KEYS)} belong to the "
                               f"record quantities {RECORD_QUANTITIES}")
    target = Target(quantity, _num(data.get("value"), f"{where}.value"), sigma,
                  str(data.get("source", "")), str(data.get("mode", "")),
                  _num(data.get("airspeed", 0.0), f"{where}.airspeed"),
                  _num(data.get("setting_angle_deg", 0.0), f"{where}.setting_angle_deg"),
                  bool(data.get("stall", quantity in SWEEP_QUANTITIES)),
                  bool(data.get("geometric_nonlinearity", True)),
                  dict(data.get("overrides") or {}), grid,
                  _num(data.get("initial_root_pitch_deg", 1.0), f"{where}.initial_root_pitch_deg"),
                  **record)
    if bag is None:
        return target
    return replace(target, value=record_feature(quantity, x, rate, target))


@dataclass(frozen=True)
class _BagSource:
    """Where a record target's measured value comes from."""

    path: Path                              # resolved against the calibration file's folder
    name: str                               # as written in the file
    window: tuple[float, float] | None      # s from the bag's first sample


def _record_fields(data: Mapping, where: str, base_dir: Path | None
                   ) -> tuple[dict[str, Any], _BagSource | None]:
    """The record-target fields of ``data`` (Target keywords), validated, and its bag."""
    out: dict[str, Any] = {"channel": str(data.get("channel", "root_pitch"))}
    for key, default in (("duration", 8.0), ("settle", 4.0), ("cam_amplitude_deg", 0.0),
                         ("cam_frequency_hz", 0.0)):
        out[key] = _num(data.get(key, default), f"{where}.{key}")
    if not 0.0 <= out["settle"] < out["duration"] <= 600.0:
        raise CalibrationError(f"{where}: 0 ≤ settle < duration ≤ 600 s")
    if _num(data.get("airspeed", 0.0), f"{where}.airspeed") < 0.0:
        raise CalibrationError(f"{where}.airspeed: ≥ 0")
    if out["cam_amplitude_deg"] and out["cam_frequency_hz"] <= 0.0:
        raise CalibrationError(f"{where}: a cam amplitude needs cam_frequency_hz > 0")
    band = data.get("band_hz", [0.5, 100.0])
    if not isinstance(band, Sequence) or len(band) != 2:
        raise CalibrationError(f"{where}.band_hz: [low, high] in Hz")
    low, high = (_num(v, f"{where}.band_hz") for v in band)
    if not 0.0 <= low < high:
        raise CalibrationError(f"{where}.band_hz: 0 ≤ low < high")
    out["band_hz"] = (low, high)
    if "bag" not in data:
        if "window_s" in data:
            raise CalibrationError(f"{where}.window_s: only with a bag")
        return out, None
    path = Path(str(data["bag"]))
    if not path.is_absolute() and base_dir is not None:
        path = base_dir / path
    window = None
    if "window_s" in data:
        given = data["window_s"]
        if not isinstance(given, Sequence) or len(given) != 2:
            raise CalibrationError(f"{where}.window_s: [start, stop] s from the bag's "
                                   "first sample")
        start, stop = (_num(v, f"{where}.window_s") for v in given)
        if not 0.0 <= start < stop:
            raise CalibrationError(f"{where}.window_s: 0 ≤ start < stop")
        window = (start, stop)
    return out, _BagSource(path, str(data["bag"]), window)


def record_feature(quantity: str, x: np.ndarray, sample_rate: float, target: Any) -> float:
    """The record target's feature of the samples ``x`` (model or bag: the same function)."""
    from blade_analysis.lco import peak_bounds
    from blade_analysis.spectra import dominant_peak, power_spectrum

    x = np.asarray(x, dtype=float)
    if x.size < 64 or not np.all(np.isfinite(x)):
        raise CalibrationError(f"{target.channel}: {x.size} samples, or non-finite ones: "
                               "too short a record for its spectrum")
    degrees = target.channel in ANGLE_CHANNELS
    if quantity == "sample":
        k = int(round((target.time_s - target.settle) * sample_rate))
        if not 0 <= k < x.size:
            raise CalibrationError(f"{target.channel}: t = {target.time_s:g} s is outside the "
                                   "record")
        return float(math.degrees(x[k]) if degrees else x[k])
    freq, psd = power_spectrum(x - x.mean(), sample_rate)
    if quantity == "psd_level":
        level = float(np.interp(target.frequency_hz, freq, psd))
        if not level > 0.0:
            raise CalibrationError(f"{target.channel}: no power at {target.frequency_hz:g} Hz")
        return math.log10(level)
    low, high = target.band_hz
    peak = dominant_peak(freq, psd, fmin=low, fmax=high)
    if peak is None:
        raise CalibrationError(f"{target.channel}: no spectral peak in {low:g}-{high:g} Hz")
    if quantity == "psd_peak_frequency":
        return float(peak.frequency)
    bounds = peak_bounds(x, sample_rate, peak.frequency)
    amplitude = 0.5 * (bounds.mean_upper - bounds.mean_lower)
    return float(math.degrees(amplitude) if degrees else amplitude)


def _bag_window(bag: _BagSource, channel: str, where: str) -> tuple[np.ndarray, float]:
    """(the samples, the sample rate [Hz]) of the bag's channel, within its window."""
    from blade_analysis.bag import BagError, read_measurements

    path, window = bag.path, bag.window
    try:
        measured = read_measurements(path)
    except (BagError, OSError) as exc:
        raise CalibrationError(f"{where}.bag: {exc}") from exc
    if channel not in measured.channels:
        raise CalibrationError(f"{where}.channel: {channel!r} is not in {path} "
                               f"(it has {measured.channels})")
    stamps = measured.stamps
    x = measured.channel(channel)
    if stamps.size < 64:
        raise CalibrationError(f"{where}.bag: {stamps.size} samples, too few")
    rate = round(1.0 / float(np.median(np.diff(stamps))), 3)
    if window is not None:
        keep = (stamps - stamps[0] >= window[0] - 1e-9) & (stamps - stamps[0] <= window[1] + 1e-9)
        x = x[keep]
    return x, rate


def calibration_from_dict(data: Any, base_dir: str | Path | None = None) -> CalibrationSpec:
    """Validate a calibration file's content (msg_docs/calibration_file.md)."""
    if not isinstance(data, Mapping):
        raise CalibrationError("a calibration file is a mapping")
    known = {"calibration", "description", "blade", "overrides", "parameters", "targets",
             "held_out", "speeds", "starts", "seed"}
    if set(data) - known:
        raise CalibrationError(f"unknown keys {sorted(set(data) - known)}")
    from blade_sim.params import load_blade
    from blade_sim.system import output_channel_names

    blade = data.get("blade")
    if not isinstance(blade, str):
        raise CalibrationError("blade: a shipped model name or a blade file")
    overrides = dict(data.get("overrides") or {})
    try:
        base = load_blade(blade, overrides)
    except (BladeSimError, ValueError) as exc:
        raise CalibrationError(f"blade {blade!r}: {exc}") from exc
    params_in = data.get("parameters")
    if not isinstance(params_in, Mapping) or not params_in:
        raise CalibrationError("parameters: at least one blade field to fit")
    parameters = []
    for name, spec in params_in.items():
        where = f"parameters.{name}"
        if not isinstance(spec, Mapping) or "bounds" not in spec:
            raise CalibrationError(f"{where}: give bounds: [lower, upper]")
        lower, upper = (_num(v, f"{where}.bounds") for v in spec["bounds"])
        if not lower < upper:
            raise CalibrationError(f"{where}.bounds: lower < upper")
        section, _, key = str(name).partition(".")
        try:
            if "initial" in spec:
                initial = _num(spec["initial"], f"{where}.initial")
            elif name in POLAR_PARAMETERS:
                initial = _polar_defaults()[name]
            else:
                initial = float(base.raw[section][key])
        except (KeyError, TypeError, ValueError) as exc:
            raise CalibrationError(f"{where}: not a numeric field of the blade file "
                                   f"(nor one of {POLAR_PARAMETERS})") from exc
        if not lower <= initial <= upper:
            raise CalibrationError(f"{where}: the initial value {initial:g} is outside the bounds")
        prior = spec.get("prior")
        if prior is not None:
            mean, std = (_num(v, f"{where}.prior") for v in prior)
            if std <= 0:
                raise CalibrationError(f"{where}.prior: [mean, std] with std > 0")
            prior = (mean, std)
        parameters.append(Parameter(str(name), lower, upper, initial, prior))
    folder = None if base_dir is None else Path(base_dir)
    targets = tuple(t for i, entry in enumerate(data.get("targets") or [])
                    for t in _targets(entry, f"targets[{i}]", folder))
    if not targets:
        raise CalibrationError("targets: at least one")
    held = tuple(t for i, entry in enumerate(data.get("held_out") or [])
                 for t in _targets(entry, f"held_out[{i}]", folder))
    channels = output_channel_names(base.instruments)
    for t in (*targets, *held):
        if t.quantity in RECORD_QUANTITIES and t.channel not in channels:
            raise CalibrationError(f"channel {t.channel!r}: one of {channels}")
    speeds = data.get("speeds", {"start": 5.0, "stop": 60.0, "step": 1.0})
    grid = tuple(float(u) for u in np.arange(_num(speeds["start"], "speeds.start"),
                                              _num(speeds["stop"], "speeds.stop"),
                                              _num(speeds["step"], "speeds.step")))
    starts = data.get("starts", 4)
    if isinstance(starts, bool) or not isinstance(starts, int) or not 0 <= starts <= 256:
        raise CalibrationError(f"starts: an integer 0 … 256, got {starts!r}")
    return CalibrationSpec(str(data.get("calibration", "calibration")), blade, overrides,
                           tuple(parameters), targets, held, grid, starts,
                           int(data.get("seed", 0)))


def load_calibration(path: str | Path) -> CalibrationSpec:
    import yaml

    from blade_sim.textfiles import InputFileError, load_yaml, read_text_file

    try:
        data, _lines = load_yaml(read_text_file(path))
    except (InputFileError, yaml.YAMLError) as exc:
        raise CalibrationError(f"{path}: {exc}") from exc
    return calibration_from_dict(data, Path(path).resolve().parent)


# --------------------------------------------------------------------------------- the model
def _value(spec: CalibrationSpec, values: Sequence[float], target: Target,
           cache: dict) -> float:
    """One target's model value at the parameter ``values``."""
    from blade_sim.params import load_blade
    from blade_sim.stability import _label, flutter_search, linear_modes
    from blade_sim.system import BladeSystem, OperatingPoint

    fields = _fields(spec, values)
    model = load_blade(spec.blade, {**spec.overrides, **target.overrides, **fields})
    theta0 = math.radians(target.setting_angle_deg)
    if target.quantity in SWEEP_QUANTITIES:
        return _sweep_value(model, target, theta0, values, cache)
    if target.quantity in RECORD_QUANTITIES:
        return _record_value(model, target, theta0, values, cache)
    if target.quantity in ("flutter_speed", "flutter_frequency"):
        key = ("flutter", tuple(values), json.dumps(target.overrides, sort_keys=True),
               target.setting_angle_deg, target.stall, target.geometric_nonlinearity)
        if key not in cache:
            cache[key] = flutter_search(model, spec.speeds, setting_angle=theta0,
                                        geometric_nonlinearity=target.geometric_nonlinearity,
                                        stall=target.stall)
        result = cache[key]
        out = result.flutter_speed if target.quantity == "flutter_speed" \
            else result.flutter_frequency
        if out is None:
            raise CalibrationError(f"no flutter below {spec.speeds[-1]:g} m/s at "
                                   f"{fields}: widen speeds")
        return float(out)
    system = BladeSystem(model, OperatingPoint(
        airspeed=target.airspeed, setting_angle=theta0, stall=target.stall,
        geometric_nonlinearity=target.geometric_nonlinearity))
    if target.quantity == "static_tip_twist":
        from blade_sim.statics import solve_static

        return math.degrees(solve_static(system).tip_elastic_twist)
    modes = linear_modes(system)
    n = system.structure.n
    mass = system.structure.mass
    found = [f for f, s, osc in zip(modes.frequency, modes.shapes.T, modes.oscillatory)
             if osc and _label(s, mass, n) == target.mode]
    if not found:
        raise CalibrationError(f"no {target.mode!r} mode at {target.airspeed:g} m/s")
    return float(min(found))


def _polar_defaults() -> dict[str, float]:
    from blade_sim import polar_fit

    return {"polar.stall_angle_deg": polar_fit.STALL_ANGLE_DEG,
            "polar.stall_width_deg": polar_fit.STALL_WIDTH_DEG,
            "polar.lift_drop": polar_fit.LIFT_DROP}


def _fields(spec: CalibrationSpec, values: Sequence[float]) -> dict[str, Any]:
    """Blade-file overrides for the parameter ``values``: the polar parameters become a
    regenerated ``airfoil.static_polar`` and ``airfoil.stall_angle``."""
    from blade_sim.polar_fit import inline_polar

    fields = {p.name: float(v) for p, v in zip(spec.parameters, values)
              if p.name not in POLAR_PARAMETERS}
    polar = {p.name: float(v) for p, v in zip(spec.parameters, values)
             if p.name in POLAR_PARAMETERS}
    if polar:
        fit = {**_polar_defaults(), **polar}
        fields["airfoil.static_polar"] = inline_polar(
            stall_angle_deg=fit["polar.stall_angle_deg"],
            stall_width_deg=fit["polar.stall_width_deg"], lift_drop=fit["polar.lift_drop"])
        fields["airfoil.stall_angle"] = math.radians(fit["polar.stall_angle_deg"])
    return fields


def _sweep_value(model: Any, target: Target, theta0: float, values: Sequence[float],
                 cache: dict) -> float:
    """Onset or divergence speed: the grid sweep (cached per case), then bisection between the
    last grid point without and the first with the event, to 1/32 of the grid step."""
    from blade_tunnel.sweeps import NONPERIODIC, lco_sweep

    def run(speeds: Sequence[float]) -> list:
        return lco_sweep(model, speeds, setting_angle=theta0,
                         geometric_nonlinearity=target.geometric_nonlinearity,
                         stall=target.stall,
                         initial_root_pitch=math.radians(target.initial_root_pitch_deg),
                         duration=6.0, settle=4.0, processes=1)

    def event(point: Any) -> bool:
        if target.quantity == "divergence_speed":
            return point.status == "diverged"
        return point.status in ("lco", "growing", "diverged", *NONPERIODIC)

    key = ("sweep", tuple(values), json.dumps(target.overrides, sort_keys=True), theta0,
           target.stall, target.geometric_nonlinearity, target.speeds,
           target.initial_root_pitch_deg)
    if key not in cache:
        cache[key] = run(target.speeds)
    points = cache[key]
    first = next((k for k, p in enumerate(points) if event(p)), None)
    if first is None:
        raise CalibrationError(f"no {target.quantity.replace('_', ' ')} within "
                               f"{target.speeds[0]:g}-{target.speeds[-1]:g} m/s")
    if first == 0:
        return float(points[0].airspeed)
    lo, hi = points[first - 1].airspeed, points[first].airspeed
    for _ in range(5):
        mid = 0.5 * (lo + hi)
        if event(run([mid])[0]):
            hi = mid
        else:
            lo = mid
    return float(hi)


def _record_value(model: Any, target: Target, theta0: float, values: Sequence[float],
                  cache: dict) -> float:
    """A record target's feature of the simulated channel (one run per case, cached)."""
    from blade_sim.excitation import Excitation
    from blade_sim.integrate import simulate
    from blade_sim.system import BladeSystem, OperatingPoint

    key = ("record", tuple(values), json.dumps(target.overrides, sort_keys=True), theta0,
           target.stall, target.geometric_nonlinearity, target.airspeed, target.channel,
           target.duration, target.settle, target.cam_amplitude_deg, target.cam_frequency_hz,
           target.sample_rate, target.initial_root_pitch_deg)
    if key not in cache:
        excitation = None
        if target.cam_amplitude_deg:
            from blade_excitation.waveforms import Sine

            excitation = Excitation(pitch=Sine(math.radians(target.cam_amplitude_deg),
                                               target.cam_frequency_hz))
        system = BladeSystem(model, OperatingPoint(
            airspeed=target.airspeed, setting_angle=theta0, stall=target.stall,
            geometric_nonlinearity=target.geometric_nonlinearity), excitation)
        pluck = math.radians(target.initial_root_pitch_deg)
        run = simulate(system, target.duration, sample_rate=target.sample_rate,
                       initial_state=system.pluck_state(pluck) if pluck else None)
        if run.status != "completed":
            raise CalibrationError(f"{target.label}: the run {run.message}")
        start = int(round(target.settle * target.sample_rate))
        cache[key] = run.channel(target.channel)[start:]
    return record_feature(target.quantity, cache[key], target.sample_rate, target)


def evaluate(spec: CalibrationSpec, values: Sequence[float], targets: Sequence[Target],
             cache: dict | None = None) -> np.ndarray:
    """The model values of ``targets`` at the parameter ``values``."""
    cache = {} if cache is None else cache
    return np.array([_value(spec, values, t, cache) for t in targets])


@dataclass
class CalibrationResult:
    spec: CalibrationSpec
    values: np.ndarray
    std: np.ndarray
    correlation: np.ndarray
    condition: float
    cost: float
    fitted: list[dict[str, Any]]
    held_out: list[dict[str, Any]]
    starts: list[dict[str, Any]]
    initial_values: np.ndarray

    @property
    def identifiable(self) -> bool:
        """JᵀJ well conditioned: the targets pin every parameter down."""
        return self.condition < IDENTIFIABLE_CONDITION

    def as_dict(self) -> dict[str, Any]:
        names = [p.name for p in self.spec.parameters]
        return {"calibration": self.spec.name, "blade": self.spec.blade,
                "parameters": [{"name": n, "initial": float(p.initial), "value": float(v),
                                "std": float(s), "interval_90": [float(v - Z90 * s),
                                                                 float(v + Z90 * s)],
                                "bounds": [p.lower, p.upper], "prior": p.prior,
                                "at_bound": bool(np.isclose(v, p.lower, rtol=0, atol=1e-4 * (p.upper - p.lower))
                                                 or np.isclose(v, p.upper, rtol=0, atol=1e-4 * (p.upper - p.lower)))}
                               for n, p, v, s in zip(names, self.spec.parameters, self.values,
                                                     self.std)],
                "correlation": self.correlation.tolist(), "condition_number": self.condition,
                "identifiable": self.identifiable,
                "cost": self.cost, "targets": self.fitted, "held_out": self.held_out,
                "starts": self.starts}


def _rows(spec: CalibrationSpec, targets: Sequence[Target], model: np.ndarray,
          std: np.ndarray | None = None) -> list[dict[str, Any]]:
    out = []
    for k, t in enumerate(targets):
        row = {"target": t.label, "source": t.source, "value": t.value, "sigma": t.sigma,
               "model": float(model[k]), "residual": float(model[k] - t.value),
               "normalised": float((model[k] - t.value) / t.sigma)}
        if std is not None:
            row["model_std"] = float(std[k])
        out.append(row)
    return out


def calibrate(spec: CalibrationSpec) -> CalibrationResult:
    """Fit the parameters (see the module docstring)."""
    from scipy.optimize import least_squares
    from scipy.stats import qmc

    params = spec.parameters
    lower = np.array([p.lower for p in params])
    upper = np.array([p.upper for p in params])
    span = upper - lower
    sigma = np.array([t.sigma for t in spec.targets])
    goal = np.array([t.value for t in spec.targets])
    cache: dict = {}

    def physical(x: np.ndarray) -> np.ndarray:
        return lower + span * x

    def residuals(x: np.ndarray) -> np.ndarray:
        p = physical(x)
        try:
            r = (evaluate(spec, p, spec.targets, cache) - goal) / sigma
        except CalibrationError:
            r = np.full(goal.size, 1e3)           # no flutter there: far from every target
        priors = [(v - q.prior[0]) / q.prior[1] for v, q in zip(p, params) if q.prior]
        return np.concatenate([r, priors])

    x0 = (np.array([p.initial for p in params]) - lower) / span
    starts = [x0]
    if spec.starts:
        sobol = qmc.Sobol(len(params), scramble=True, seed=spec.seed)
        starts += list(sobol.random_base2(max(0, math.ceil(math.log2(spec.starts))))[:spec.starts])
    tried = []
    best = None
    everything = (*spec.targets, *spec.held_out)
    stepped = any(t.quantity in SWEEP_QUANTITIES for t in everything)
    recorded = any(t.quantity in RECORD_QUANTITIES for t in everything)
    diff_step = SWEEP_DIFF_STEP if stepped else (RECORD_DIFF_STEP if recorded else 1e-4)
    for x in starts:
        sol = least_squares(residuals, np.clip(x, 0, 1), bounds=(0.0, 1.0), diff_step=diff_step,
                            x_scale=1.0, max_nfev=200)
        tried.append({"start": physical(x).tolist(), "value": physical(sol.x).tolist(),
                      "cost": float(sol.cost)})
        if best is None or sol.cost < best.cost:
            best = sol
    assert best is not None            # starts is not empty
    values = physical(best.x)
    jac = best.jac / span[None, :]                    # ∂r/∂p in physical units
    jtj = jac.T @ jac
    cov = np.linalg.pinv(jtj)
    std = np.sqrt(np.maximum(np.diag(cov), 0.0))
    denom = np.outer(std, std)
    correlation = np.where(denom > 0, cov / np.where(denom > 0, denom, 1.0), 0.0)
    eig = np.linalg.eigvalsh(jtj)
    condition = float(eig[-1] / eig[0]) if eig[0] > 0 else math.inf
    fitted_model = evaluate(spec, values, spec.targets, cache)
    held_rows = []
    if spec.held_out:
        predicted = evaluate(spec, values, spec.held_out, cache)
        # the linearised uncertainty of each prediction: central differences in p
        grad = np.empty((len(spec.held_out), len(params)))
        for j, p in enumerate(params):
            h = (SWEEP_DIFF_STEP if stepped else max(RECORD_DIFF_STEP, 1e-3)) * span[j]
            up, down = values.copy(), values.copy()
            up[j] = min(p.upper, values[j] + h)
            down[j] = max(p.lower, values[j] - h)
            grad[:, j] = (evaluate(spec, up, spec.held_out, cache)
                          - evaluate(spec, down, spec.held_out, cache)) / (up[j] - down[j])
        pstd = np.sqrt(np.maximum(np.einsum("ij,jk,ik->i", grad, cov, grad), 0.0))
        held_rows = _rows(spec, spec.held_out, predicted, pstd)
    return CalibrationResult(spec, values, std, correlation, condition, float(best.cost),
                             _rows(spec, spec.targets, fitted_model), held_rows, tried,
                             np.array([p.initial for p in params]))


def write_report(result: CalibrationResult, folder: str | Path, *, plots: bool = True) -> Path:
    """``calibration.json``, ``report.md`` and ``residuals.png`` in ``folder``."""
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    data = result.as_dict()
    (folder / "calibration.json").write_text(json.dumps(data, indent=1, default=str) + "\n")
    lines = [f"# Calibration: {result.spec.name}", "", f"Blade `{result.spec.blade}`; "
             f"weighted least squares from {len(data['starts'])} starts (lowest cost "
             f"{result.cost:.4g}); condition number of JᵀJ {result.condition:.3g}.", "",
             *([f"**Not identifiable:** JᵀJ is (near) singular (condition {result.condition:.3g} "
                f"> {IDENTIFIABLE_CONDITION:g}): fewer independent targets than parameters, or a "
                "parameter held at a bound. The σ and intervals below are the pseudo-inverse's, "
                "not confidence intervals.", ""]
               if not result.identifiable else []),
             "| parameter | initial | fitted | σ | 90 % interval | bounds | note |",
             "|---|---|---|---|---|---|---|"]
    for p in data["parameters"]:
        lo, hi = p["interval_90"]
        lines.append(f"| `{p['name']}` | {p['initial']:.6g} | {p['value']:.6g} | "
                     f"{p['std']:.3g} | {lo:.6g} … {hi:.6g} | {p['bounds'][0]:g} … "
                     f"{p['bounds'][1]:g} | {'at a bound' if p['at_bound'] else ''} |")
    names = [p["name"] for p in data["parameters"]]
    if len(names) > 1:
        lines += ["", "Correlation of the fitted parameters:", "",
                  "| | " + " | ".join(f"`{n}`" for n in names) + " |",
                  "|---|" + "---|" * len(names)]
        for n, row in zip(names, data["correlation"]):
            lines.append(f"| `{n}` | " + " | ".join(f"{v:+.2f}" for v in row) + " |")
    for title, rows in (("Fitted targets", data["targets"]), ("Held-out targets (predicted, "
                                                                 "not fitted)", data["held_out"])):
        if not rows:
            continue
        lines += ["", f"## {title}", "", "| target | source | value ± σ | model | residual | "
                  "residual / σ |", "|---|---|---|---|---|---|"]
        for r in rows:
            model = f"{r['model']:.4g}" + (f" ± {r['model_std']:.2g}" if "model_std" in r else "")
            lines.append(f"| {r['target']} | {r['source']} | {r['value']:g} ± {r['sigma']:g} | "
                         f"{model} | {r['residual']:+.3g} | {r['normalised']:+.2f} |")
    (folder / "report.md").write_text("\n".join(lines) + "\n", encoding="utf-8")
    if plots:
        from blade_tunnel.plots import plot_calibration

        plot_calibration(data, folder / "residuals.png")
    return folder / "report.md"

