"""Bad command-line input (issue 17): one line naming the argument, exit status 2, nothing run
(argparse refuses it before the command starts), no traceback."""

from __future__ import annotations

import numpy as np
import pytest

from blade_analysis.bag import BagWriter, JointStateEncoder, bag_info
from blade_tunnel.cli import main


@pytest.fixture(scope="module")
def bag(tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "bag"
    stamps = np.arange(1, 3001, dtype=np.int64) * 1_000_000
    rows = np.random.default_rng(0).normal(size=(stamps.size, 4)) * 1e-3
    encoder = JointStateEncoder(["root_pitch", "tip_twist", "tip_flap", "tip_lag"])
    with BagWriter(path) as writer:
        writer.add_topic("/blade/measurements", "sensor_msgs/msg/JointState")
        writer.write_many("/blade/measurements", stamps, encoder.encode_array(stamps, rows))
    return path


@pytest.mark.parametrize("argv,message", [
    (["--update-period", "0"], "argument --update-period: 0 is not a finite number in [0.01"),
    (["--window", "nan"], "argument --window: nan is not a finite number"),
    (["--window", "abc"], "argument --window: 'abc' is not a number"),
    (["--sample-rate", "0"], "argument --sample-rate: 0 is not a finite number in [10"),
    (["--sample-rate", "1e9"], "argument --sample-rate: 1e9 is not a finite number"),
    (["--report", "/no/such/dir/report.json"], "argument --report: directory /no/such/dir"),
    (["--plot", "/no/such/dir/p.png"], "argument --plot: directory /no/such/dir"),
])
def test_bag_analyze_refuses_bad_arguments(bag, capsys, argv, message):
    with pytest.raises(SystemExit) as exit_:
        main(["bag", "analyze", str(bag), *argv])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_bag_analyze_refuses_a_sample_rate_the_bag_contradicts(bag, capsys):
    assert main(["bag", "analyze", str(bag), "--sample-rate", "2000"]) == 2
    err = capsys.readouterr().err
    assert "the bag's samples are 1000 Hz apart" in err
    assert main(["bag", "analyze", str(bag)]) == 0            # the bag's own rate


@pytest.mark.parametrize("argv,message", [
    (["--duration", "1e9"], "argument --duration: 1e9 is not a finite number in (0, 600]"),
    (["--duration", "-1"], "argument --duration"),
    (["--airspeed", "200"], "argument --airspeed: 200 is not a finite number in [0, 89.3"),
    (["--output", "/no/such/dir/x.csv"], "argument --output: directory /no/such/dir"),
    (["--cam-amplitude", "30"], "argument --cam-amplitude"),
    (["--sample-rate", "inf"], "argument --sample-rate"),
])
def test_simulate_refuses_bad_arguments_before_it_runs(capsys, argv, message):
    with pytest.raises(SystemExit) as exit_:
        main(["simulate", "model_II", *argv])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err


def test_simulate_refuses_an_excitation_above_nyquist(capsys):
    assert main(["simulate", "model_II", "--cam-amplitude", "1", "--frequency", "600"]) == 2
    assert "at or above the Nyquist frequency (500 Hz)" in capsys.readouterr().err


def test_a_bag_with_no_messages_has_zero_duration(tmp_path):
    with BagWriter(tmp_path / "empty") as writer:
        writer.add_topic("/x", "std_msgs/msg/Float64")
    info = bag_info(tmp_path / "empty")
    assert info["messages"] == 0 and info["duration_s"] == 0.0 and info["start_ns"] is None


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_bag_info_reports_the_data_not_a_lying_metadata_file(tmp_path, capsys, storage):
    """Issue 28: a metadata.yaml that says 1 534 007 messages over 10⁶ s, over a bag of 500
    samples: `bag info` counts the data (mcap: chunk headers and message indexes; sqlite3: the
    messages table) and says where metadata.yaml disagrees."""
    import yaml

    path = tmp_path / "lying"
    stamps = np.arange(1, 501, dtype=np.int64) * 1_000_000
    rows = np.zeros((stamps.size, 1))
    encoder = JointStateEncoder(["root_pitch"])
    with BagWriter(path, storage=storage) as writer:
        writer.add_topic("/blade/measurements", "sensor_msgs/msg/JointState")
        writer.write_many("/blade/measurements", stamps, encoder.encode_array(stamps, rows))
    meta_file = path / "metadata.yaml"
    meta = yaml.safe_load(meta_file.read_text())
    info = meta["rosbag2_bagfile_information"]
    info["message_count"] = 1534007
    info["duration"]["nanoseconds"] = 1_000_000 * 10**9
    for topic in info["topics_with_message_count"]:
        topic["message_count"] = 1534007
    meta_file.write_text(yaml.safe_dump(meta))
    assert main(["bag", "info", str(path)]) == 0
    out = capsys.readouterr().out
    assert f"{path}: 500 messages, 0.499 s" in out, out
    assert "note: metadata.yaml says 1534007 messages; the data holds 500" in out, out
    found = bag_info(path)
    assert found["topics"]["/blade/measurements"]["count"] == 500
    assert (found["start_ns"], found["end_ns"]) == (1_000_000, 500_000_000)


def test_bag_info_of_a_sound_bag_has_no_note(bag):
    assert bag_info(bag)["notes"] == [] and bag_info(bag)["messages"] == 3000
