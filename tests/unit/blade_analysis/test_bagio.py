"""Bag writing, reading, info and recovery with rosbags (no ROS graph needed)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from blade_analysis.bagio import (TYPESTORE, BagError, BagWriter, bag_info, qos_record,
                                  read_measurements, recover)

TOPIC = "/blade/measurements"


def _joint_state(k: int) -> bytes:
    JointState = TYPESTORE.types["sensor_msgs/msg/JointState"]
    Header = TYPESTORE.types["std_msgs/msg/Header"]
    Time = TYPESTORE.types["builtin_interfaces/msg/Time"]
    sec, nsec = divmod(k * 1_000_000, 1_000_000_000)
    msg = JointState(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id="blade_root"),
                     name=[f"channel_{i}" for i in range(18)],
                     position=np.full(18, k * 1e-3), velocity=np.zeros(0), effort=np.zeros(0))
    return bytes(TYPESTORE.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


@pytest.mark.parametrize("storage,compress", [("mcap", False), ("mcap", True),
                                              ("sqlite3", False)])
def test_round_trip(tmp_path, storage, compress):
    bag = tmp_path / "bag"
    with BagWriter(bag, storage=storage, compress=compress) as writer:
        writer.add_topic(TOPIC, "sensor_msgs/msg/JointState", [qos_record()])
        for k in range(1, 501):
            writer.write(TOPIC, k * 1_000_000, _joint_state(k))
        writer.set_metadata("blade_tunnel.note", "round trip")
    info = bag_info(bag)
    assert info["topics"][TOPIC]["count"] == 500
    assert info["custom_data"]["blade_tunnel.note"] == "round trip"
    data = read_measurements(bag)
    np.testing.assert_allclose(data.stamps, np.arange(1, 501) * 1e-3)
    np.testing.assert_allclose(data.channel("channel_3"), np.arange(1, 501) * 1e-3)
    with pytest.raises(BagError, match="exists already"):
        BagWriter(bag)


@pytest.mark.parametrize("compress", [False, True])
def test_recover_a_killed_mcap_bag(tmp_path, compress):
    """Snapshot the file mid-recording (no footer, no metadata.yaml), as a SIGKILL leaves it."""
    bag = tmp_path / "live"
    writer = BagWriter(bag, compress=compress)
    writer.add_topic(TOPIC, "sensor_msgs/msg/JointState", [qos_record()])
    for k in range(1, 6001):  # > 3 MiB: several 1 MiB chunks reach the disk
        writer.write(TOPIC, k * 1_000_000, _joint_state(k))
    writer._writer.storage.bio.flush()  # noqa: SLF001  (what the OS had when the process died)
    killed = tmp_path / "killed"
    killed.mkdir()
    shutil.copy(next(bag.glob("*.mcap")), killed / "killed.mcap")
    writer.close()
    with pytest.raises(BagError):
        bag_info(killed)  # unreadable as it is
    summary = recover(killed)
    recovered = summary["messages"][TOPIC]
    # The bound: only the chunk still being filled (< 1 MiB of messages) is lost.
    per_chunk = 2**20 // len(_joint_state(1)) + 1
    assert 0 < 6000 - recovered <= per_chunk
    data = read_measurements(summary["output"])
    np.testing.assert_allclose(data.stamps, np.arange(1, recovered + 1) * 1e-3)
    assert "blade_tunnel.recovered_from" in bag_info(summary["output"])["custom_data"]


def test_bad_bags_give_clear_errors(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="cannot read bag"):
        bag_info(tmp_path / "empty")
    with pytest.raises(BagError, match="no .mcap file"):
        recover(tmp_path / "empty")
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match="not an mcap file"):
        recover(junk)
