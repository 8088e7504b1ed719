"""Blade and rig parameters: the YAML blade-file format, its validation and SI dataclasses.

A blade file describes any uniform, untwisted, cantilevered blade or wing with a root that is
either clamped or restrained by a pitch spring (optionally with freeplay and preload). Every
quantity is SI with angles in radians. The shipped files ``model_I.yaml`` and ``model_II.yaml``
(in :mod:`blade_sim.data`) are Table 1 of Tang & Dowell (1993) converted as in
``physics.md`` §2.

Sign convention for chordwise offsets (one convention for both): **positive toward the leading
edge**, i.e. ahead of the elastic axis. Table 1's ȳ_am = -0.1 (model II) is a mass centroid
0.1 c *aft* of the EA, so ``mass_centroid_offset = -0.1 c``. Table 1's ȳ_ac = -0.05 enters the
paper as dM_x = dM_0 - y_ac dF_w, i.e. the aerodynamic centre is 0.05 c *ahead* of the EA, so
``aerodynamic_centre_offset = +0.05 c`` (physics.md §3.2 and the flutter check of §9).

The file has these sections (``*`` = required): ``blade*``, ``root*``, ``environment*``,
``airfoil*``, ``onera``, ``discretisation``, ``instruments``. See ``msg_docs/blade_file.md``
for every field with its unit, range and default.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from .errors import ParameterError
from .textfiles import InputFileError, load_yaml, read_text_file

__all__ = [
    "AirfoilParameters",
    "BladeModel",
    "BladeStructure",
    "Discretisation",
    "Environment",
    "Instruments",
    "OneraParameters",
    "RootParameters",
    "StaticPolar",
    "load_blade",
    "blade_from_dict",
    "shipped_blade_path",
]

# ---------------------------------------------------------------------------------------------
# A tiny schema: each field has a kind, a unit (for messages and docs), a default and a check.
# ---------------------------------------------------------------------------------------------

_REQUIRED = object()


@dataclass(frozen=True)
class _Field:
    kind: str  # "float", "int", "bool", "str", "choice", "pair", "floats", "polar"
    unit: str = ""
    default: Any = _REQUIRED
    low: float | None = None  # inclusive unless open_low
    high: float | None = None
    open_low: bool = False
    choices: tuple[str, ...] = ()
    doc: str = ""


def _positive(unit: str, doc: str, default: Any = _REQUIRED, high: float | None = None) -> _Field:
    return _Field("float", unit, default, low=0.0, open_low=True, high=high, doc=doc)


SCHEMA: dict[str, dict[str, _Field]] = {
    "blade": {
        "span": _positive("m", "R, root to tip", high=1e3),
        "chord": _positive("m", "c", high=1e2),
        "mass_per_length": _positive("kg/m", "m, uniform", high=1e4),
        "flap_bending_stiffness": _positive("N m^2", "EI_1, bending normal to the chord", high=1e10),
        "lag_bending_stiffness": _positive("N m^2", "EI_2, chordwise (lag) bending", high=1e10),
        "torsional_stiffness": _positive("N m^2", "GJ", high=1e10),
        "mass_radius_of_gyration": _positive("m", "K_m, section radius of gyration about the EA",
                                             high=1e2),
        "mass_centroid_offset": _Field(
            "float", "m", doc="e, mass centroid ahead of the EA (negative = aft)"),
        "aerodynamic_centre_offset": _Field(
            "float", "m", doc="aerodynamic centre ahead of the EA (negative = aft)"),
        "structural_damping_ratio": _Field(
            "float", "-", 0.0, low=0.0, high=0.5, doc="modal damping ratio of every structural mode"),
    },
    "root": {
        "condition": _Field("choice", "", choices=("clamped", "spring"), doc="root pitch condition"),
        "pitch_stiffness": _Field(
            "float", "N m/rad", 0.0, low=0.0, high=1e9, doc="K_phi_s, required > 0 for a spring root"),
        "freeplay_half_width": _Field(
            "float", "rad", 0.0, low=0.0, high=0.5, doc="phi_a, half-width of the dead band (Eq. 4)"),
        "freeplay_centre": _Field(
            "float", "rad", 0.0, low=-0.5, high=0.5, doc="centre of the dead band in spring twist"),
        "preload_moment": _Field(
            "float", "N m", 0.0, low=-1e6, high=1e6,
            doc="spring moment inside the dead band (the preload of Eq. 4)"),
    },
    "environment": {
        "air_density": _Field("float", "kg/m^3", low=0.0, high=2.0, doc="rho"),
        "gravity": _Field("bool", "", doc="gravity stiffening along the span (vertical blade)"),
        "gravitational_acceleration": _Field("float", "m/s^2", 9.80665, low=0.0, high=30.0),
    },
    "airfoil": {
        "name": _Field("str", "", "unnamed"),
        "lift_curve_slope": _positive("1/rad", "a_0 of the attached-flow lift", high=10.0),
        "stall_angle": _Field(
            "float", "rad", low=0.0, high=math.pi / 2, open_low=True, doc="alpha_st; dC = 0 below"),
        "zero_lift_drag": _Field("float", "-", low=0.0, high=1.0, doc="C_d0"),
        "attached_drag_quadratic": _Field(
            "float", "1/rad^2", 0.0, low=0.0, high=10.0, doc="k_d in C_d,att = C_d0 + k_d alpha^2"),
        "zero_lift_moment": _Field("float", "-", 0.0, low=-1.0, high=1.0, doc="C_m0 about c/4"),
        "static_polar": _Field(
            "polar", "", doc="static C_l, C_d, C_m vs alpha: CSV path (relative to the file) "
            "or a mapping with lists alpha_deg, cl, cd, cm"),
    },
    "onera": {
        "reference_axis": _Field(
            "choice", "", "elastic_axis", choices=("elastic_axis", "quarter_chord"),
            doc="axis of the Theodorsen apparent-mass / pitch-rate coefficients (physics.md U5)"),
        "lambda_lift": _Field("float", "-", 0.17, low=0.0, high=5.0, open_low=True),
        "alpha_lift": _Field("float", "-", 0.53, low=0.0, high=1.0),
        "drag_rate": _Field("float", "-", 0.0, doc="s_d of Eq. 14 (physics.md U4)"),
        "stall_r": _Field("pair", "-", (0.2, 0.1), doc="sqrt(r) = r0 + r2 dC_L^2"),
        "stall_a": _Field("pair", "-", (0.25, 0.1), doc="a = a0 + a2 dC_L^2"),
        "stall_e": _Field("pair", "-", (0.0, -0.6), doc="e = e0 + e2 dC_L^2"),
        "stall_e_form": _Field(
            "choice", "", "petot", choices=("petot", "paper"),
            doc="petot: -(r dC + e dC'); paper (Eq. 9): -r (dC + e dC') (physics.md U2)"),
        "inflow_angle": _Field(
            "choice", "", "small_angle", choices=("small_angle", "paper", "exact"),
            doc="phi_lambda: w'/(U+v'), Eq. 5's w'/(U+v'+w' theta0), or atan2 (physics.md U12)"),
    },
    "discretisation": {
        "modes": _Field("int", "-", 2, low=1, high=8, doc="N per direction (flap, lag, torsion)"),
        "strips": _Field("int", "-", 4, low=1, high=64, doc="NN aerodynamic strips"),
        "strip_rule": _Field(
            "choice", "", "midpoint", choices=("midpoint", "gauss"),
            doc="midpoint: NN equal strips (the paper); gauss: Gauss-Legendre stations"),
        "torsion_basis": _Field(
            "choice", "", "linear_modes", choices=("linear_modes", "free_root"),
            doc="linear_modes: normal modes of the root condition; free_root: 1, sqrt2 cos(j pi x)"),
    },
    "instruments": {
        "bending_gauge_stations": _Field("floats", "-", (0.04, 0.29), low=0.0, high=1.0),
        "torsion_gauge_stations": _Field("floats", "-", (0.08, 0.33), low=0.0, high=1.0),
        "flap_gauge_fibre_distance": _Field("float", "m", 2.33e-3, low=0.0),
        "lag_gauge_fibre_distance": _Field("float", "m", 5.45e-3, low=0.0),
        "torsion_gauge_shear_arm": _Field("float", "m", 4.66e-3, low=0.0),
    },
}
_OPTIONAL_SECTIONS = {"onera", "discretisation", "instruments"}
_TOP_LEVEL_EXTRA = {"name", "description", "source"}


# ---------------------------------------------------------------------------------------------
# Dataclasses (SI)
# ---------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class BladeStructure:
    """Uniform beam properties (Eqs. 1-3). SI; offsets positive toward the leading edge."""

    span: float
    chord: float
    mass_per_length: float
    flap_bending_stiffness: float
    lag_bending_stiffness: float
    torsional_stiffness: float
    mass_radius_of_gyration: float
    mass_centroid_offset: float
    aerodynamic_centre_offset: float
    structural_damping_ratio: float

    @property
    def semichord(self) -> float:
        """b = c/2 [m]."""
        return 0.5 * self.chord


@dataclass(frozen=True)
class RootParameters:
    """Root pitch condition and the freeplay law with preload (Eq. 4, physics.md §5)."""

    condition: str
    pitch_stiffness: float
    freeplay_half_width: float
    freeplay_centre: float
    preload_moment: float

    @property
    def has_freeplay(self) -> bool:
        """True when the dead band has a non-zero width."""
        return self.condition == "spring" and self.freeplay_half_width > 0.0


@dataclass(frozen=True)
class Environment:
    """Air and gravity."""

    air_density: float
    gravity: bool
    gravitational_acceleration: float


@dataclass(frozen=True)
class StaticPolar:
    """Tabulated static section coefficients (about c/4) against angle of attack [rad]."""

    alpha: np.ndarray
    cl: np.ndarray
    cd: np.ndarray
    cm: np.ndarray
    source: str


@dataclass(frozen=True)
class AirfoilParameters:
    """Attached-flow data and the static polar that defines the stall deficits dC (§4.5)."""

    name: str
    lift_curve_slope: float
    stall_angle: float
    zero_lift_drag: float
    attached_drag_quadratic: float
    zero_lift_moment: float
    static_polar: StaticPolar


@dataclass(frozen=True)
class OneraParameters:
    """ONERA coefficients and the uncertain modelling choices of physics.md §10."""

    reference_axis: str
    lambda_lift: float
    alpha_lift: float
    drag_rate: float
    stall_r: tuple[float, float]
    stall_a: tuple[float, float]
    stall_e: tuple[float, float]
    stall_e_form: str
    inflow_angle: str


@dataclass(frozen=True)
class Discretisation:
    """Galerkin and strip discretisation (Eq. 10, "NN" strips)."""

    modes: int
    strips: int
    strip_rule: str
    torsion_basis: str


@dataclass(frozen=True)
class Instruments:
    """Strain-gauge stations (fractions of span) and gauge geometry."""

    bending_gauge_stations: tuple[float, ...]
    torsion_gauge_stations: tuple[float, ...]
    flap_gauge_fibre_distance: float
    lag_gauge_fibre_distance: float
    torsion_gauge_shear_arm: float


@dataclass(frozen=True)
class BladeModel:
    """A validated blade file. ``raw`` keeps the normalised mapping for round trips."""

    name: str
    blade: BladeStructure
    root: RootParameters
    environment: Environment
    airfoil: AirfoilParameters
    onera: OneraParameters
    discretisation: Discretisation
    instruments: Instruments
    raw: Mapping[str, Any] = field(repr=False, compare=False, default_factory=dict)
    base_dir: Path | None = field(repr=False, compare=False, default=None)

    def with_overrides(self, overrides: Mapping[str, Any]) -> BladeModel:
        """Return a re-validated copy with dotted-key overrides, e.g. ``{"discretisation.modes": 3}``."""
        return blade_from_dict(_apply_overrides(self.raw, overrides), base_dir=self.base_dir)


# ---------------------------------------------------------------------------------------------
# Loading and validation
# ---------------------------------------------------------------------------------------------


def shipped_blade_path(name: str) -> Path:
    """Path of a blade file shipped with the package, e.g. ``"model_II"``."""
    stem = name[:-5] if name.endswith(".yaml") else name
    path = Path(str(resources.files("blade_sim.data").joinpath(f"{stem}.yaml")))
    if not path.is_file():
        raise ParameterError("blade_file", f"no shipped blade file named {name!r}")
    return path


def load_blade(path: str | Path, overrides: Mapping[str, Any] | None = None) -> BladeModel:
    """Load and validate a blade file.

    Parameters
    ----------
    path : str or Path
        A YAML file, or the name of a shipped model (``"model_I"``, ``"model_II"``).
    overrides : mapping, optional
        Dotted-key overrides applied before validation, e.g. ``{"root.freeplay_half_width": 0.026}``.

    Raises
    ------
    ParameterError
        Unreadable or malformed YAML, a missing, unknown or out-of-range field; the message
        names the field.
    """
    p = Path(path)
    if not p.exists() and p.suffix == "" and "/" not in str(path):
        p = shipped_blade_path(str(path))
    try:
        data, _lines = load_yaml(read_text_file(p))
    except InputFileError as exc:
        raise ParameterError("blade_file", str(exc)) from exc
    except yaml.YAMLError as exc:
        raise ParameterError("blade_file", f"{p} is not valid YAML: {exc}") from exc
    if not isinstance(data, Mapping):
        raise ParameterError("blade_file", f"{p} must hold a mapping of sections")
    if overrides:
        data = _apply_overrides(data, overrides)
    return blade_from_dict(data, base_dir=p.parent)


def blade_from_dict(data: Mapping[str, Any], base_dir: Path | None = None) -> BladeModel:
    """Validate a blade mapping (as read from YAML) and build the :class:`BladeModel`."""
    if not isinstance(data, Mapping):
        raise ParameterError("blade_file", "must be a mapping of sections")
    unknown = set(data) - set(SCHEMA) - _TOP_LEVEL_EXTRA
    if unknown:
        raise ParameterError(
            sorted(unknown)[0], f"unknown section; expected one of {sorted(SCHEMA)}")
    normalised: dict[str, Any] = {k: data[k] for k in _TOP_LEVEL_EXTRA if k in data}
    sections: dict[str, dict[str, Any]] = {}
    for section, fields in SCHEMA.items():
        given = data.get(section)
        if given is None:
            if section not in _OPTIONAL_SECTIONS:
                raise ParameterError(section, "missing required section")
            given = {}
        if not isinstance(given, Mapping):
            raise ParameterError(section, "must be a mapping of fields")
        extra = set(given) - set(fields)
        if extra:
            name = sorted(extra)[0]
            raise ParameterError(
                f"{section}.{name}", f"unknown field; allowed fields are {sorted(fields)}")
        values: dict[str, Any] = {}
        for name, spec in fields.items():
            dotted = f"{section}.{name}"
            if name not in given or given[name] is None:
                if spec.default is _REQUIRED:
                    raise ParameterError(dotted, f"missing required field ({spec.doc or spec.unit})")
                raw_value = spec.default
            else:
                raw_value = given[name]
            values[name] = _check(dotted, spec, raw_value, base_dir)
        sections[section] = values
        normalised[section] = {k: _plain(v) for k, v in values.items()}

    _cross_checks(sections)
    polar = sections["airfoil"]["static_polar"]
    normalised["airfoil"]["static_polar"] = copy.deepcopy(data["airfoil"]["static_polar"])
    airfoil = AirfoilParameters(**{**sections["airfoil"], "static_polar": polar})
    return BladeModel(
        name=str(data.get("name", "unnamed blade")),
        blade=BladeStructure(**sections["blade"]),
        root=RootParameters(**sections["root"]),
        environment=Environment(**sections["environment"]),
        airfoil=airfoil,
        onera=OneraParameters(**sections["onera"]),
        discretisation=Discretisation(**sections["discretisation"]),
        instruments=Instruments(**sections["instruments"]),
        raw=normalised,
        base_dir=base_dir,
    )


def _plain(value: Any) -> Any:
    if isinstance(value, StaticPolar):
        return value.source
    if isinstance(value, tuple):
        return list(value)
    return value


def _cross_checks(s: dict[str, dict[str, Any]]) -> None:
    blade, root = s["blade"], s["root"]
    if root["condition"] == "spring" and root["pitch_stiffness"] <= 0.0:
        raise ParameterError("root.pitch_stiffness", "must be > 0 N m/rad for a spring root")
    if root["condition"] == "clamped":
        for name in ("freeplay_half_width", "preload_moment", "freeplay_centre"):
            if root[name] != 0.0:
                raise ParameterError(f"root.{name}", "only applies to a spring root")
    if s["discretisation"]["torsion_basis"] == "free_root" and root["condition"] == "clamped":
        raise ParameterError(
            "discretisation.torsion_basis", "free_root needs a spring root (a clamped root has none)")
    if blade["mass_radius_of_gyration"] ** 2 <= blade["mass_centroid_offset"] ** 2:
        raise ParameterError(
            "blade.mass_radius_of_gyration",
            "must exceed |mass_centroid_offset| (the section inertia about its centroid is > 0)")
    for name in ("mass_centroid_offset", "aerodynamic_centre_offset"):
        if abs(blade[name]) > blade["chord"]:
            raise ParameterError(f"blade.{name}", "is larger than the chord")


def _check(dotted: str, spec: _Field, value: Any, base_dir: Path | None) -> Any:
    unit = f" {spec.unit}" if spec.unit and spec.unit != "-" else ""
    if spec.kind == "bool":
        if not isinstance(value, bool):
            raise ParameterError(dotted, f"must be true or false, got {value!r}")
        return value
    if spec.kind == "str":
        if not isinstance(value, str):
            raise ParameterError(dotted, f"must be a string, got {value!r}")
        return value
    if spec.kind == "choice":
        if value not in spec.choices:
            raise ParameterError(dotted, f"must be one of {list(spec.choices)}, got {value!r}")
        return value
    if spec.kind == "polar":
        return _load_polar(dotted, value, base_dir)
    if spec.kind in ("pair", "floats"):
        if not isinstance(value, (list, tuple)) or not value:
            raise ParameterError(dotted, f"must be a non-empty list of numbers, got {value!r}")
        if spec.kind == "pair" and len(value) != 2:
            raise ParameterError(dotted, f"must be a list of two numbers, got {value!r}")
        items = tuple(_number(f"{dotted}[{i}]", v) for i, v in enumerate(value))
        for i, v in enumerate(items):
            _range(f"{dotted}[{i}]", spec, v, unit)
        return items
    if spec.kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParameterError(dotted, f"must be an integer, got {value!r}")
        _range(dotted, spec, value, "")
        return value
    number = _number(dotted, value)
    _range(dotted, spec, number, unit)
    return number


def _number(dotted: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ParameterError(dotted, f"must be a number, got {value!r}")
    number = float(value)
    if not math.isfinite(number):
        raise ParameterError(dotted, f"must be finite, got {value!r}")
    return number


def _range(dotted: str, spec: _Field, v: float, unit: str) -> None:
    if spec.low is not None and (v < spec.low or (spec.open_low and v <= spec.low)):
        rel = ">" if spec.open_low else ">="
        raise ParameterError(dotted, f"must be {rel} {spec.low:g}{unit}, got {v:g}{unit}")
    if spec.high is not None and v > spec.high:
        raise ParameterError(dotted, f"must be <= {spec.high:g}{unit}, got {v:g}{unit}")


#: A static polar table is a few hundred rows; far more is not a polar.
MAX_POLAR_BYTES = 1024 * 1024


def _load_polar(dotted: str, value: Any, base_dir: Path | None) -> StaticPolar:
    if isinstance(value, str):
        path = Path(value)
        if not path.is_absolute():
            candidates = [(base_dir or Path.cwd()) / path,
                          Path(str(resources.files("blade_sim.data").joinpath(value)))]
            path = next((c for c in candidates if c.is_file()), candidates[0])
        try:
            text = read_text_file(path, max_bytes=MAX_POLAR_BYTES)
        except InputFileError as exc:
            raise ParameterError(dotted, f"polar table: {exc}") from exc
        try:
            table = np.loadtxt(text.splitlines(), delimiter=",", comments="#", ndmin=2)
        except ValueError:   # (numpy's message quotes the line: not echoed)
            raise ParameterError(dotted, f"{path} is not a CSV table of numbers "
                                 "alpha_deg,cl,cd,cm") from None
        if table.shape[1] != 4:
            raise ParameterError(dotted, f"{path} must have 4 columns alpha_deg,cl,cd,cm")
        columns = {"alpha_deg": table[:, 0], "cl": table[:, 1], "cd": table[:, 2],
                   "cm": table[:, 3]}
        source = value
    elif isinstance(value, Mapping):
        missing = {"alpha_deg", "cl", "cd", "cm"} - set(value)
        if missing:
            raise ParameterError(f"{dotted}.{sorted(missing)[0]}", "missing column")
        try:
            columns = {k: np.asarray(value[k], dtype=float) for k in ("alpha_deg", "cl", "cd", "cm")}
        except (TypeError, ValueError) as exc:
            raise ParameterError(dotted, f"columns must be lists of numbers: {exc}") from exc
        source = "inline table"
    else:
        raise ParameterError(dotted, "must be a CSV path or a mapping of columns")
    n = columns["alpha_deg"].size
    for key, col in columns.items():
        if col.ndim != 1 or col.size != n:
            raise ParameterError(f"{dotted}.{key}", "columns must be 1-D and of equal length")
        if not np.all(np.isfinite(col)):
            raise ParameterError(f"{dotted}.{key}", "contains a non-finite value")
    if n < 4:
        raise ParameterError(dotted, "needs at least 4 rows")
    if np.any(np.diff(columns["alpha_deg"]) <= 0):
        raise ParameterError(f"{dotted}.alpha_deg", "must be strictly increasing")
    return StaticPolar(alpha=np.radians(columns["alpha_deg"]), cl=columns["cl"],
                       cd=columns["cd"], cm=columns["cm"], source=source)


def _apply_overrides(data: Mapping[str, Any], overrides: Mapping[str, Any]) -> dict[str, Any]:
    out: dict[str, Any] = copy.deepcopy(dict(data))
    for key, value in overrides.items():
        parts = key.split(".")
        node: dict[str, Any] = out
        for part in parts[:-1]:
            child = node.setdefault(part, {})
            if not isinstance(child, dict):
                raise ParameterError(key, f"{part} is not a section")
            node = child
        node[parts[-1]] = value
    return out


def describe_schema() -> list[tuple[str, str, str, str, str]]:
    """Rows (field, unit, default, range/choices, meaning) for the blade-file documentation."""
    rows = []
    for section, fields in SCHEMA.items():
        for name, spec in fields.items():
            default = "required" if spec.default is _REQUIRED else repr(_plain(spec.default))
            if spec.choices:
                rng = " | ".join(spec.choices)
            else:
                lo = "" if spec.low is None else (f"> {spec.low:g}" if spec.open_low else f">= {spec.low:g}")
                hi = "" if spec.high is None else f"<= {spec.high:g}"
                rng = ", ".join(x for x in (lo, hi) if x)
            rows.append((f"{section}.{name}", spec.unit, default, rng, spec.doc))
    return rows

