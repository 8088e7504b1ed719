"""Bifurcation and basin maps: many trajectories over a grid of settings, on Dask.

A **map file** (YAML, msg_docs/map_file.md) names the blade, the fixed settings, the axes (the
airspeed, the initial root pitch φ_r(0), θ₀, or any blade-file field) with their values, the
duration, the settle time and the channel measured. Every grid point is one trajectory of
:func:`blade_tunnel.sweeps.lco_sweep`'s kind: the static equilibrium (branch-wise with freeplay)
plucked by φ_r(0), integrated without forcing, classified over the window after ``settle`` by
the analyzer's motion classes (one vocabulary with the live analysis).

The grid is cut into **batches** (trajectories that share the blade and θ₀, at most
``batch_size``), each one compiled ensemble (:func:`blade_sim.integrate.simulate_ensemble`,
one numba thread): a batch's rows depend only on the map file, so the table is the same
whatever the number of workers, where they run, or the order in which batches finish. Each
finished batch is written to ``batches/batch-NNNNN.parquet`` (atomically), so a map that is
interrupted and started again skips them (resumable). A batch that fails is retried
(``retries``) and then reported in ``metadata.json`` and the exit status; its rows are never
silently dropped.

:func:`run_map` runs the batches serially in this process (``workers=0``), on a local Dask
cluster of ``workers`` processes (the default: one per core, nothing to start), or on an
existing cluster (``scheduler="tcp://host:8786"``).

Outputs (``output`` directory): ``results.parquet`` (one row per trajectory, sorted by index;
Parquet: columnar, typed, with the section values as a list column, read by pandas, polars,
DuckDB or pyarrow), ``metadata.json`` (the map, the axes, counts, failed batches, versions,
wall time) and plots (bifurcation diagram, regime map, amplitude map).
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import platform
import sys
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from blade_sim.errors import BladeSimError
from blade_tunnel.errors import BladeTunnelError
from blade_sim.threads import ALL_THREAD_VARIABLES, one_thread_in_children

__all__ = ["MapSpec", "MapBatch", "MapFileError", "load_map", "map_from_dict", "batches",
           "run_batch", "run_map", "read_results", "COLUMNS"]

#: Axis names with units the map file gives in degrees (converted to radians inside).
DEGREE_AXES = {"initial_root_pitch_deg": "initial_root_pitch", "setting_angle_deg":
               "setting_angle"}
OPERATING_AXES = ("airspeed", *DEGREE_AXES)
#: Result columns besides the axes.
COLUMNS = ("trajectory", "status", "motion_class", "upper", "lower", "mean", "amplitude",
           "frequency", "peak_scatter", "divergence_time", "section")
MAX_TRAJECTORIES = 1_000_000


class MapFileError(BladeTunnelError):
    """A map file is invalid; the message names the field."""


@dataclass(frozen=True)
class MapSpec:
    """A parsed map file (SI inside; the axis values as given, degrees for the *_deg axes)."""

    name: str
    blade: str
    overrides: dict[str, Any]
    setting_angle_deg: float
    airspeed: float               # m/s, where airspeed is not an axis
    initial_root_pitch_deg: float  # φ_r(0), where it is not an axis
    stall: bool
    geometric_nonlinearity: bool
    axes: dict[str, tuple[float, ...]]
    duration: float
    settle: float
    channel: str
    sample_rate: float = 1000.0
    batch_size: int = 32
    retries: int = 2
    base_dir: str = "."

    @property
    def shape(self) -> tuple[int, ...]:
        return tuple(len(v) for v in self.axes.values())

    @property
    def size(self) -> int:
        return int(np.prod(self.shape)) if self.axes else 0

    def digest(self) -> str:
        """A hash of everything that decides the rows (for resuming into the same folder)."""
        text = json.dumps(asdict(self), sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class MapBatch:
    """Trajectories ``indices`` of the grid, sharing ``blade_values`` (blade-field axes) and θ₀."""

    index: int
    indices: tuple[int, ...]


def _number(value: Any, where: str, low: float | None = None, high: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise MapFileError(f"{where}: must be a finite number, got {value!r}")
    if (low is not None and value < low) or (high is not None and value > high):
        raise MapFileError(f"{where}: {value!r} is outside {low} … {high}")
    return float(value)


def _axis_values(name: str, spec: Any) -> tuple[float, ...]:
    if isinstance(spec, Mapping):
        unknown = set(spec) - {"start", "stop", "num", "step"}
        if unknown:
            raise MapFileError(f"axes.{name}: unknown keys {sorted(unknown)}")
        start = _number(spec.get("start"), f"axes.{name}.start")
        stop = _number(spec.get("stop"), f"axes.{name}.stop")
        if "num" in spec:
            num = spec["num"]
            if isinstance(num, bool) or not isinstance(num, int) or not 1 <= num <= 100_000:
                raise MapFileError(f"axes.{name}.num: an integer 1 … 100000, got {num!r}")
            values = np.linspace(start, stop, num)
        elif "step" in spec:
            step = _number(spec["step"], f"axes.{name}.step")
            if step <= 0 or (stop - start) / step > 100_000:
                raise MapFileError(f"axes.{name}.step: must be > 0 and give ≤ 100000 values")
            values = start + step * np.arange(int(math.floor((stop - start) / step + 1e-9)) + 1)
        else:
            raise MapFileError(f"axes.{name}: give num or step with start and stop")
        return tuple(float(v) for v in values)
    if isinstance(spec, Sequence) and not isinstance(spec, str) and len(spec) > 0:
        return tuple(_number(v, f"axes.{name}[{i}]") for i, v in enumerate(spec))
    raise MapFileError(f"axes.{name}: a list of values or {{start, stop, num|step}}")


def map_from_dict(data: Any, *, base_dir: str | Path = ".") -> MapSpec:
    """Validate a map file's content (see msg_docs/map_file.md)."""
    if not isinstance(data, Mapping):
        raise MapFileError("a map file is a mapping")
    known = {"map", "description", "blade", "overrides", "setting_angle_deg", "aerodynamics",
             "airspeed", "initial_root_pitch_deg", "axes", "duration", "settle", "channel",
             "sample_rate", "batch_size", "retries"}
    unknown = set(data) - known
    if unknown:
        raise MapFileError(f"unknown keys {sorted(unknown)} (known: {sorted(known)})")
    name = str(data.get("map", "map"))
    blade = data.get("blade")
    if not isinstance(blade, str) or not blade:
        raise MapFileError("blade: a shipped model name or a blade file path")
    overrides = dict(data.get("overrides") or {})
    aero = dict(data.get("aerodynamics") or {})
    if set(aero) - {"stall", "geometric_nonlinearity"}:
        raise MapFileError(f"aerodynamics: unknown keys {sorted(set(aero) - {'stall', 'geometric_nonlinearity'})}")
    axes_in = data.get("axes")
    if not isinstance(axes_in, Mapping) or not axes_in:
        raise MapFileError("axes: at least one axis")
    axes: dict[str, tuple[float, ...]] = {}
    for axis, values in axes_in.items():
        axis = str(axis)
        if axis not in OPERATING_AXES and "." not in axis:
            raise MapFileError(f"axes.{axis}: not an axis (airspeed, initial_root_pitch_deg, "
                               f"setting_angle_deg, or a dotted blade-file field such as "
                               f"root.freeplay_half_width)")
        axes[axis] = _axis_values(axis, values)
    if "airspeed" in axes and min(axes["airspeed"]) < 0:
        raise MapFileError("axes.airspeed: airspeeds must be ≥ 0")
    duration = _number(data.get("duration", 8.0), "duration", 0.01, 3600.0)
    settle = _number(data.get("settle", 0.5 * duration), "settle", 0.0, duration)
    if settle >= duration:
        raise MapFileError(f"settle={settle} s must be shorter than duration={duration} s")
    batch_size = data.get("batch_size", 32)
    if isinstance(batch_size, bool) or not isinstance(batch_size, int) or not 1 <= batch_size <= 4096:
        raise MapFileError(f"batch_size: an integer 1 … 4096, got {batch_size!r}")
    retries = data.get("retries", 2)
    if isinstance(retries, bool) or not isinstance(retries, int) or not 0 <= retries <= 10:
        raise MapFileError(f"retries: an integer 0 … 10, got {retries!r}")
    spec = MapSpec(
        name=name, blade=blade, overrides=overrides,
        setting_angle_deg=_number(data.get("setting_angle_deg", 0.0), "setting_angle_deg",
                                  -28.0, 28.0),
        airspeed=_number(data.get("airspeed", 10.0), "airspeed", 0.0, 200.0),
        initial_root_pitch_deg=_number(data.get("initial_root_pitch_deg", 1.0),
                                       "initial_root_pitch_deg", -17.0, 17.0),
        stall=bool(aero.get("stall", True)),
        geometric_nonlinearity=bool(aero.get("geometric_nonlinearity", True)),
        axes=axes, duration=duration, settle=settle,
        channel=str(data.get("channel", "tip_twist")),
        sample_rate=_number(data.get("sample_rate", 1000.0), "sample_rate", 10.0, 20000.0),
        batch_size=batch_size, retries=retries, base_dir=str(base_dir))
    if spec.size > MAX_TRAJECTORIES:
        raise MapFileError(f"{spec.size} trajectories: at most {MAX_TRAJECTORIES} per map")
    _model_for(spec, {})          # the blade and its overrides load (fails early, not per batch)
    return spec


def load_map(path: str | Path) -> MapSpec:
    """Read and validate a map file."""
    import yaml

    from blade_sim.textfiles import InputFileError, load_yaml, read_text_file

    try:
        data, _lines = load_yaml(read_text_file(path))
    except (InputFileError, yaml.YAMLError) as exc:
        raise MapFileError(f"{path}: {exc}") from exc
    return map_from_dict(data, base_dir=Path(path).resolve().parent)


def _model_for(spec: MapSpec, fields: Mapping[str, float]):
    from blade_sim.params import load_blade

    blade = spec.blade
    candidate = Path(spec.base_dir) / blade
    if candidate.suffix in (".yaml", ".yml") and candidate.exists():
        blade = str(candidate)
    try:
        return load_blade(blade, {**spec.overrides, **fields})
    except (BladeSimError, ValueError) as exc:
        raise MapFileError(f"blade {spec.blade!r} with {dict({**spec.overrides, **fields})}: "
                           f"{exc}") from exc


def _grid_values(spec: MapSpec, index: int) -> dict[str, float]:
    position = np.unravel_index(index, spec.shape)
    return {axis: values[k] for (axis, values), k in zip(spec.axes.items(), position)}


def _model_key(spec: MapSpec, values: Mapping[str, float]) -> tuple:
    return tuple(values[a] for a in spec.axes if a not in ("airspeed", "initial_root_pitch_deg"))


def batches(spec: MapSpec) -> list[MapBatch]:
    """The grid cut into batches: trajectories that share every axis but the airspeed and
    φ_r(0), in grid order, at most ``batch_size`` each (a pure function of the map file)."""
    groups: dict[tuple, list[int]] = {}
    for k in range(spec.size):
        groups.setdefault(_model_key(spec, _grid_values(spec, k)), []).append(k)
    out: list[MapBatch] = []
    for members in groups.values():
        for start in range(0, len(members), spec.batch_size):
            out.append(MapBatch(len(out), tuple(members[start:start + spec.batch_size])))
    return out


def run_batch(spec: MapSpec, batch: MapBatch) -> list[dict[str, Any]]:
    """The rows of one batch (a Dask task; also run in-process): one compiled ensemble on one
    numba thread, so the rows do not depend on where it runs."""
    import numba

    from blade_tunnel.sweeps import _ensemble_sweep

    first = _grid_values(spec, batch.indices[0])
    fields = {a: v for a, v in first.items() if a not in OPERATING_AXES}
    model = _model_for(spec, fields)
    theta0 = math.radians(first.get("setting_angle_deg", spec.setting_angle_deg))
    jobs = []
    for k in batch.indices:
        values = _grid_values(spec, k)
        jobs.append((float(values.get("airspeed", spec.airspeed)),
                     math.radians(values.get("initial_root_pitch_deg",
                                             spec.initial_root_pitch_deg))))
    from threadpoolctl import threadpool_limits

    threads = numba.get_num_threads()
    numba.set_num_threads(1)
    try:
        # and one BLAS thread (the model's assembly, the statics): the serial run in a process
        # with more BLAS threads then rounds as the workers do
        with threadpool_limits(limits=1, user_api="blas"):
            points = _ensemble_sweep(model, jobs, theta0, spec.geometric_nonlinearity,
                                     spec.stall, spec.duration, spec.settle, spec.channel,
                                     spec.sample_rate, None, 1)
    finally:
        numba.set_num_threads(threads)
    rows = []
    for k, p in zip(batch.indices, points):
        row: dict[str, Any] = {"trajectory": int(k), **_grid_values(spec, k)}
        row.update(status=p.status, motion_class=p.motion_class, upper=p.upper, lower=p.lower,
                   mean=p.mean, amplitude=p.amplitude, frequency=p.frequency,
                   peak_scatter=p.peak_scatter,
                   divergence_time=p.divergence_time,
                   section=list(p.section))
        rows.append(row)
    return rows


# ------------------------------------------------------------------------------- storage
def _table(spec: MapSpec, rows: list[dict[str, Any]]):
    import pyarrow as pa

    columns: dict[str, Any] = {"trajectory": pa.array([r["trajectory"] for r in rows], pa.int64())}
    for axis in spec.axes:
        columns[axis] = pa.array([float(r[axis]) for r in rows], pa.float64())
    for name in ("status", "motion_class"):
        columns[name] = pa.array([r[name] for r in rows], pa.string())
    for name in ("upper", "lower", "mean", "amplitude", "frequency", "peak_scatter"):
        columns[name] = pa.array([float(r[name]) for r in rows], pa.float64())
    columns["divergence_time"] = pa.array([r["divergence_time"] for r in rows], pa.float64())
    columns["section"] = pa.array([r["section"] for r in rows], pa.list_(pa.float64()))
    return pa.table(columns)


def _write_atomic(table, path: Path) -> None:
    import pyarrow.parquet as pq

    tmp = path.with_suffix(".parquet.tmp")
    pq.write_table(table, tmp)
    os.replace(tmp, path)


def _batch_path(output: Path, batch: MapBatch) -> Path:
    return output / "batches" / f"batch-{batch.index:05d}.parquet"


def _finished(output: Path, batch: MapBatch) -> bool:
    import pyarrow.parquet as pq

    path = _batch_path(output, batch)
    if not path.exists():
        return False
    try:
        table = pq.read_table(path, columns=["trajectory"])
    except Exception:  # noqa: BLE001 - a damaged file is redone, not trusted
        return False
    return tuple(table.column("trajectory").to_pylist()) == batch.indices


def read_results(output: str | Path):
    """The results table of a finished map (a ``pyarrow.Table``)."""
    import pyarrow.parquet as pq

    return pq.read_table(Path(output) / "results.parquet")


# ---------------------------------------------------------------------------------- running
@dataclass
class MapRun:
    """What :func:`run_map` did."""

    output: Path
    trajectories: int
    batches: int
    skipped: int                      # batches found finished (resumed)
    failed: list[dict[str, Any]] = field(default_factory=list)
    wall_time: float = 0.0
    workers: str = ""

    @property
    def complete(self) -> bool:
        return not self.failed


def _progress_printer(total: int, stream=sys.stderr) -> Callable[[int], None]:
    start = time.monotonic()

    def report(done: int) -> None:
        elapsed = time.monotonic() - start
        rate = done / elapsed if elapsed > 0 else 0.0
        eta = (total - done) / rate if rate > 0 else math.inf
        print(f"  {done}/{total} trajectories, {rate:.1f}/s, ETA "
              f"{'—' if not math.isfinite(eta) else f'{eta:.0f} s'}", file=stream, flush=True)

    return report


def run_map(spec: MapSpec, output: str | Path, *, workers: int | None = None,
            scheduler: str | None = None, progress: Callable[[int], None] | None = None,
            plots: bool = True, connect_timeout: float = 30.0) -> MapRun:
    """Run every unfinished batch of ``spec`` into ``output`` and assemble the table.

    ``workers=0`` runs serially here; ``scheduler`` connects to a running Dask scheduler;
    otherwise a local cluster of ``workers`` processes (default: the cores) is started and
    stopped. Raises :class:`MapFileError` if ``output`` holds another map's batches.
    """
    output = Path(output)
    (output / "batches").mkdir(parents=True, exist_ok=True)
    stamp = output / "map_digest.txt"
    digest = spec.digest()
    if stamp.exists() and stamp.read_text().strip() != digest:
        raise MapFileError(f"{output} holds the batches of another map (digest "
                           f"{stamp.read_text().strip()}, this map {digest}): use a new folder")
    stamp.write_text(digest + "\n")
    todo = [b for b in batches(spec)]
    pending = [b for b in todo if not _finished(output, b)]
    run = MapRun(output, spec.size, len(todo), len(todo) - len(pending))
    done = sum(len(b.indices) for b in todo if b not in pending)
    report = progress or (lambda _done: None)
    start = time.monotonic()

    def finish(batch: MapBatch, rows: list[dict[str, Any]]) -> None:
        nonlocal done
        _write_atomic(_table(spec, rows), _batch_path(output, batch))
        done += len(batch.indices)
        report(done)

    if workers == 0 and scheduler is None:
        run.workers = "serial (this process)"
        for batch in pending:
            error = None
            for _attempt in range(spec.retries + 1):
                try:
                    finish(batch, run_batch(spec, batch))
                    error = None
                    break
                except Exception as exc:  # noqa: BLE001 - reported, never dropped
                    error = exc
            if error is not None:
                run.failed.append({"batch": batch.index, "trajectories": list(batch.indices),
                                   "error": f"{type(error).__name__}: {error}"})
    elif pending:
        run.workers = _run_on_dask(spec, pending, workers, scheduler, finish, run,
                                   connect_timeout)
    run.wall_time = time.monotonic() - start
    _assemble(spec, output, todo, run, plots)
    return run


def _run_on_dask(spec: MapSpec, pending: list[MapBatch], workers: int | None,
                 scheduler: str | None, finish, run: MapRun, connect_timeout: float) -> str:
    from distributed import Client, LocalCluster, as_completed

    cluster = None
    if scheduler is None:
        count = workers or os.cpu_count() or 1
        # one BLAS and one numba thread per worker process: the cores go to the workers
        with one_thread_in_children(ALL_THREAD_VARIABLES):
            cluster = LocalCluster(n_workers=count, threads_per_worker=1, processes=True,
                                   host="127.0.0.1", dashboard_address=None)
        client = Client(cluster)
        where = f"local Dask cluster, {count} worker processes"
    else:
        try:
            client = Client(scheduler, timeout=connect_timeout)
        except (OSError, TimeoutError, ValueError) as exc:
            raise MapFileError(f"cannot reach the Dask scheduler {scheduler!r}: {exc}") from exc
        where = f"Dask scheduler {scheduler}"
    try:
        futures = {client.submit(run_batch, spec, batch, retries=spec.retries, pure=False,
                                 key=f"blade-map-{spec.digest()}-{batch.index}"): batch
                   for batch in pending}
        for future in as_completed(futures):
            batch = futures[future]
            try:
                rows = future.result()
            except Exception as exc:  # noqa: BLE001 - reported, never dropped
                run.failed.append({"batch": batch.index, "trajectories": list(batch.indices),
                                   "error": f"{type(exc).__name__}: {exc}"})
                continue
            finish(batch, rows)
    finally:
        client.close()
        if cluster is not None:
            cluster.close()
    return where


def _assemble(spec: MapSpec, output: Path, todo: list[MapBatch], run: MapRun,
              plots: bool) -> None:
    import pyarrow as pa
    import pyarrow.parquet as pq

    tables = [pq.read_table(_batch_path(output, b)) for b in todo if _finished(output, b)]
    if tables:
        table = pa.concat_tables(tables).sort_by("trajectory")
        _write_atomic(table, output / "results.parquet")
    else:
        table = None
    counts: dict[str, int] = {}
    if table is not None:
        for status in table.column("status").to_pylist():
            counts[status] = counts.get(status, 0) + 1
    import numba

    meta = {"map": asdict(spec), "digest": spec.digest(), "trajectories": spec.size,
            "rows": 0 if table is None else table.num_rows, "batches": run.batches,
            "resumed_batches": run.skipped, "failed_batches": run.failed,
            "status_counts": counts, "workers": run.workers, "wall_time_s": run.wall_time,
            "columns": {"trajectory": "grid index (C order over the axes)",
                        **{a: "axis value as in the map file" for a in spec.axes},
                        "status": "static | growing | lco | quasi-periodic | chaotic | random | "
                                  "indeterminate | diverged",
                        "motion_class": "the classifier's description (period-n, …)",
                        "upper, lower, mean, amplitude": f"{spec.channel} over the window "
                                                         "(rad for twists, m for deflections)",
                        "frequency": "dominant frequency [Hz]",
                        "peak_scatter": "std of the local maxima / peak-to-peak",
                        "divergence_time": "s, null if it did not diverge",
                        "section": "the window's local maxima (latest 64): Poincaré section"},
            "versions": {"python": platform.python_version(), "numpy": np.__version__,
                         "numba": numba.__version__}}
    (output / "metadata.json").write_text(json.dumps(meta, indent=1, default=str) + "\n")
    if plots and table is not None:
        from blade_tunnel.plots import plot_map

        plot_map(spec, table, output)

