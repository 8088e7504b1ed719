"""The same campaign is the same experiment: bit-identical measurement data at 2x, unpaced and
with each node in its own process; every bag is re-simulated identically by ``bag rerun``, and a
bag with one sample altered is caught at that sample.

The campaign touches everything a run depends on: plucks, a cam sine, a shake-table sine, a
per-point θ₀, sensor noise, tunnel turbulence, a tunnel ramp, a safety trip and its release,
and the stop.
"""

from __future__ import annotations

import json

import numpy as np
import pytest
from rosbags.rosbag2 import Reader, Writer

from blade_analysis.bag import TYPESTORE
from blade_tunnel.cli import main
from blade_sim.interface import MEASUREMENT_BLOCKS, matches_topic

pytestmark = pytest.mark.timeout(400)

CAMPAIGN = """\
campaign: Determinism check
blade: model_II
setting_angle_deg: 2.0
aerodynamics: {stall: true}
rate_factor: 2.0
tunnel: {ramp_rate: 20.0, initial_airspeed: 12.0,
         turbulence: {intensity: 0.003, length_scale: 0.2, seed: 5}}
sensors: {noise_angle: 1.0e-4, noise_deflection: 1.0e-5}
safety: {twist_limit_deg: 3.5, on_abort: continue}
points:
  - airspeed: 14
    dwell: 1.2
    excitation: {type: pluck, amplitude_deg: 1.0, start: 0.3}
  - airspeed: 15
    dwell: 1.2
    setting_angle_deg: 4.0
    excitation: {type: sine, channel: cam_pitch, amplitude_deg: 0.5, frequency: 6.0, ramp: 0.3}
  - airspeed: 16
    dwell: 0.8
    excitation: {type: pluck, amplitude_deg: 4.0, start: 0.2}     # trips the 3.5° limit
  - airspeed: 14                                                  # releases the latch
    dwell: 2.0
    excitation: {type: sine, channel: table_lateral, amplitude_mm: 2.0, frequency: 9.0,
                 ramp: 0.2, stop: 1.8}
"""


def _blocks(bag) -> list[np.ndarray]:
    out = []
    with Reader(bag) as reader:
        conns = [c for c in reader.connections if matches_topic(c.topic, MEASUREMENT_BLOCKS)]
        for conn, _t, raw in reader.messages(connections=conns):
            out.append(np.array(TYPESTORE.deserialize_cdr(raw, conn.msgtype).data))
    return out


def _same_bits(a: list[np.ndarray], b: list[np.ndarray]) -> bool:
    return len(a) == len(b) and all(x.shape == y.shape and
                                    np.array_equal(x.view(np.uint64), y.view(np.uint64))
                                    for x, y in zip(a, b))


def _stable(summary: dict) -> dict:
    """What must agree between runs (timings, pace and tick counts aside)."""
    run = {k: v for k, v in summary["run"].items()
           if k in ("simulated_time", "samples_published", "samples_recorded", "grid_gaps",
                    "duplicates", "late_commands", "stopped_early")}
    return {"points": summary["points"], "flutter": summary["flutter_prediction"],
            "parity": summary["live_vs_offline"], "events": summary["events"], "run": run}


def _run(tmp_path, name, *options):
    path = tmp_path / "determinism.yaml"
    path.write_text(CAMPAIGN)
    out = tmp_path / name
    status = main(["run", str(path), "--output", str(out), "--quiet", "--no-plots", *options])
    return status, out, json.loads((out / "summary.json").read_text())


def _rerun(bag, capsys) -> tuple[int, str]:
    status = main(["bag", "rerun", str(bag)])
    return status, capsys.readouterr().out


def _alter_one_sample(source, target, block: int, row: int, column: int) -> None:
    """Copy a bag, with one value of one measurement block changed by one ulp."""
    with Reader(source) as reader, Writer(target, version=9) as writer:
        conns = {c.id: writer.add_connection(c.topic, c.msgtype, typestore=TYPESTORE,
                                             offered_qos_profiles=c.ext.offered_qos_profiles)
                 for c in reader.connections}
        seen = 0
        for conn, t, raw in reader.messages():
            if matches_topic(conn.topic, MEASUREMENT_BLOCKS):
                if seen == block:
                    msg = TYPESTORE.deserialize_cdr(raw, conn.msgtype)
                    width = msg.layout.dim[1].size
                    data = np.array(msg.data)
                    data[row * width + column] = np.nextafter(data[row * width + column], 1.0)
                    msg.data = data
                    raw = TYPESTORE.serialize_cdr(msg, conn.msgtype)
                seen += 1
            writer.write(conns[conn.id], t, raw)
        # the rig's configuration and command log live in the bag's /blade/events


def test_the_same_campaign_gives_bit_identical_bags_at_any_pace_and_process_layout(
        tmp_path, capsys):
    status, slow, summary_slow = _run(tmp_path, "fast2", "--fast", "2")
    assert status == 0, summary_slow["run"]
    _, fast, summary_fast = _run(tmp_path, "unpaced", "--fast", "0")
    _, procs, summary_procs = _run(tmp_path, "processes", "--fast", "20", "--processes")
    capsys.readouterr()
    reference = _blocks(slow / "bag")
    assert len(reference) > 40 and summary_slow["run"]["late_commands"] == 0
    statuses = [p["status"] for p in summary_slow["points"]]
    assert statuses == ["completed", "completed", "aborted: amplitude limit", "completed"]
    for other, summary in ((fast, summary_fast), (procs, summary_procs)):
        assert _same_bits(_blocks(other / "bag"), reference), other.name
        assert _stable(summary) == _stable(summary_slow), other.name
    assert summary_procs["run"]["mode"] == "separate processes"
    for summary in (summary_slow, summary_fast, summary_procs):   # live = offline: yes
        assert summary["live_vs_offline"]["points_identical"], summary["live_vs_offline"]
        assert summary["live_vs_offline"]["flutter_identical"], summary["live_vs_offline"]

    # every bag is a checkable experiment
    status, printed = _rerun(slow / "bag", capsys)
    assert status == 0 and "identical" in printed, printed
    altered = tmp_path / "altered"
    _alter_one_sample(slow / "bag", altered, block=7, row=13, column=3)   # tip_twist
    status, printed = _rerun(altered, capsys)
    samples = 7 * 100 + 13                # campaign blocks hold 100 samples each
    assert status == 1 and f"first difference at sample {samples} " in printed, printed
    assert "channel tip_twist" in printed and f"({samples} samples identical" in printed


def test_a_shipped_campaign_bag_reruns_identically(tmp_path, capsys):
    out = tmp_path / "shipped"
    assert main(["run", "05_forced_pitch_theta10", "--output", str(out), "--quiet",
                 "--no-plots", "--fast", "0"]) == 0
    capsys.readouterr()
    status, printed = _rerun(out / "bag", capsys)
    assert status == 0 and "identical: 1" in printed, printed
