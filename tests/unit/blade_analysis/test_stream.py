"""One stream pipeline (issue 15, part 4): blade_analysis.stream.StreamAnalyzer is what the
analyzer node, `bag analyze` and the report run; `bag analyze` takes the channels, the
reference and the modal method, and reads the sample rate from the bag."""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from blade_analysis.bag import (BagWriter, JointStateEncoder, iter_measurements, qos_record,
                                read_measurements, read_programme_marks)
from blade_analysis.offline import analyze_bag, analyze_offline
from blade_analysis.points import FlutterSummary, PointSettings
from blade_analysis.stream import StreamAnalyzer, StreamSettings
from blade_sim.integrate import simulate
from blade_sim.params import load_blade
from blade_sim.system import BladeSystem, OperatingPoint

pytestmark = pytest.mark.xdist_group("ros2cli")   # CPU-bound: not beside the timing tests

TOPIC = "/blade/measurements"
NAMES = ["tip_twist", "tip_flap", "tip_lag", "root_pitch", "airspeed"]
RATE = 500.0          # not the default 1000 Hz: the bag says what it is


@pytest.fixture(scope="module")
def pluck_bag(tmp_path_factory):
    """Two airspeed plateaus (15 and 18 m/s), each a 1° pluck decaying for 3 s, at 500 Hz."""
    model = load_blade("model_II")
    rows = []
    for speed in (15.0, 18.0):
        system = BladeSystem(model, OperatingPoint(airspeed=speed))
        run = simulate(system, 3.0, sample_rate=RATE,
                       initial_state=system.pluck_state(math.radians(1.0)))
        block = np.column_stack([run.channel(c) for c in NAMES[:4]]
                                + [np.full(run.time.size, speed)])
        rows.append(block)
    values = np.vstack(rows)
    stamps = (np.arange(1, values.shape[0] + 1) * (1e9 / RATE)).astype(np.int64)
    bag = tmp_path_factory.mktemp("stream") / "bag"
    with BagWriter(bag) as writer:
        writer.add_topic(TOPIC, "sensor_msgs/msg/JointState", [qos_record()])
        writer.write_many(TOPIC, stamps, JointStateEncoder(NAMES).encode_array(stamps, values))
    return bag, stamps * 1e-9, values


def test_the_stream_analyzer_fed_by_hand_gives_the_bag_analysis(pluck_bag):
    bag = pluck_bag[0]
    settings = PointSettings(channels=tuple(NAMES[:4]), reference="tip_flap", modal_method="era")
    stream = StreamAnalyzer(StreamSettings(sample_rate=RATE, points=settings))
    results, updates = [], 0
    for stamp, names, row in iter_measurements(bag):      # the stamps as a reader makes them
        step = stream.add(float(stamp), names, row.tolist())
        updates += step.update is not None
        results += [stream.analyze(p)[0] for p in step.points]
    results += [stream.analyze(p)[0] for p in stream.close()]
    offline = analyze_offline(bag, channels=NAMES[:4], sample_rate=RATE, reference="tip_flap",
                              modal_method="era")
    assert [r.as_dict() for r in results] == [r.as_dict() for r in offline.results]
    assert updates == len(offline.updates) > 0
    assert len(results) == 2 and all(r.motion == "decaying" for r in results)
    assert all(m.method == "era" for r in results for m in r.modes)
    assert isinstance(offline.summaries[-1], FlutterSummary)
    assert stream.summary == offline.summaries[-1]
    # the same from samples read once into memory (the run report's way)
    again = analyze_offline(bag, channels=NAMES[:4], sample_rate=RATE, reference="tip_flap",
                            modal_method="era", samples=read_measurements(bag),
                            marks=read_programme_marks(bag))
    assert again.as_report() == offline.as_report()
    assert again.as_report() == analyze_bag(bag, channels=NAMES[:4], sample_rate=RATE,
                                            reference="tip_flap", modal_method="era")


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-P", "-m", "blade_tunnel.cli", "bag", "analyze", *args],
                          capture_output=True, text=True, timeout=300)


def test_bag_analyze_takes_channels_reference_and_method_and_the_bag_rate(pluck_bag, tmp_path):
    bag = pluck_bag[0]
    report = tmp_path / "report.json"
    done = _cli(str(bag), "--channels", "tip_twist,tip_flap", "--reference", "tip_flap",
                "--modal-method", "era", "--report", str(report))
    assert done.returncode == 0, done.stderr
    data = json.loads(report.read_text())
    assert set(data["updates"][-1]["channels"]) == {"tip_twist", "tip_flap"}
    assert len(data["point_results"]) == 2
    assert all(m["method"] == "era" for r in data["point_results"] for m in r["modes"])
    # the 500 Hz of the bag, not the default 1000 Hz: a 2 s window holds 1000 samples
    assert data["updates"][-1]["channels"]["tip_flap"]["samples"] == "1000"
    bad = _cli(str(bag), "--channels", "tip_twist", "--reference", "tip_flap")
    assert bad.returncode == 2 and "--reference 'tip_flap' is not among" in bad.stderr


def test_the_point_analysis_does_not_depend_on_the_callers_blas_threads(pluck_bag):
    """The live node analyses in a worker on one BLAS thread, the offline analysis in whatever
    process calls it: analyze_and_predict pins one thread itself, so both round alike."""
    from threadpoolctl import threadpool_limits

    from blade_analysis.points import analyze_and_predict

    bag = pluck_bag[0]
    settings = PointSettings(channels=tuple(NAMES[:4]))
    stream = StreamAnalyzer(StreamSettings(sample_rate=RATE, points=settings))
    points = []
    for stamp, names, row in iter_measurements(bag):
        points += stream.add(float(stamp), names, row.tolist()).points
    points += stream.close()
    results = []
    for threads in (1, 2):
        with threadpool_limits(limits=threads, user_api="blas"):
            results.append([analyze_and_predict(p, settings, [])[0].as_dict() for p in points])
    assert results[0] == results[1]
