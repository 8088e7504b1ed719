"""Bag writing, reading, info and recovery with rosbags (no ROS graph needed)."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from blade_analysis.offline import analyze_bag
from blade_analysis.bag import TYPESTORE, BagError, BagWriter, bag_info, check_chunks, qos_record, read_measurements, recover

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
    writer._writer.storage.bio.flush()
    killed = tmp_path / "killed"
    killed.mkdir()
    shutil.copy(next(bag.glob("*.mcap")), killed / "killed.mcap")
    writer.close()
    with pytest.raises(BagError):
        bag_info(killed)  # unreadable as it is
    summary = recover(killed)
    recovered = summary["messages"][TOPIC]
    # The bound: only the chunk still being filled (< chunk_duration = 0.5 s of bag time,
    # here 500 messages 1 ms apart) is lost.
    assert 0 < 6000 - recovered <= 500
    data = read_measurements(summary["output"])
    np.testing.assert_allclose(data.stamps, np.arange(1, recovered + 1) * 1e-3)
    assert "blade_tunnel.recovered_from" in bag_info(summary["output"])["custom_data"]


def test_recover_a_killed_sqlite3_bag(tmp_path):
    """A sqlite3 recording killed in the middle of a transaction: the rows of the committed
    chunks are recovered, the open transaction rolls back; the commits hand the data to the
    kernel without waiting for the disk (an fsync that takes seconds on a busy disk would hold
    a whole chunk of taken data hostage to a SIGKILL)."""
    bag = tmp_path / "live"
    writer = BagWriter(bag, storage="sqlite3")
    conn = writer._writer.storage.conn
    assert conn.execute("PRAGMA synchronous").fetchone()[0] == 0     # OFF
    writer.add_topic(TOPIC, "sensor_msgs/msg/JointState", [qos_record()])
    for k in range(1, 1201):      # 1.2 s at 1 ms: committed at 0.5 s and 1.0 s of bag time
        writer.write(TOPIC, k * 1_000_000, _joint_state(k))
    killed = tmp_path / "killed"
    killed.mkdir()
    database = next(bag.glob("*.db3"))
    for suffix in ("", "-journal"):      # what the kernel had when the process died
        part = database.with_name(database.name + suffix)
        if part.exists():
            shutil.copy(part, killed / ("killed.db3" + suffix))
    writer.close()
    with pytest.raises(BagError):
        bag_info(killed)
    recovered = recover(killed)["messages"][TOPIC]
    assert 0 < 1200 - recovered <= 500
    # a commit boundary, not a torn transaction: each chunk ends with the message 0.5 s after
    # its first (1 → 501 ms, 502 → 1002 ms)
    assert recovered in (501, 1002)


def test_bad_bags_give_clear_errors(tmp_path):
    (tmp_path / "empty").mkdir()
    with pytest.raises(BagError, match="cannot read bag"):
        bag_info(tmp_path / "empty")
    with pytest.raises(BagError, match="no .mcap or .db3 file"):
        recover(tmp_path / "empty")
    junk = tmp_path / "junk"
    junk.mkdir()
    (junk / "junk.mcap").write_bytes(b"not an mcap file at all")
    with pytest.raises(BagError, match="not an mcap file"):
        recover(junk)


def _channels_message(k: int, names: list[str], values: list[float]) -> bytes:
    JointState = TYPESTORE.types["sensor_msgs/msg/JointState"]
    Header = TYPESTORE.types["std_msgs/msg/Header"]
    Time = TYPESTORE.types["builtin_interfaces/msg/Time"]
    sec, nsec = divmod(k * 1_000_000, 1_000_000_000)
    msg = JointState(header=Header(stamp=Time(sec=sec, nanosec=nsec), frame_id="blade_root"),
                     name=names, position=np.asarray(values, float), velocity=np.zeros(0),
                     effort=np.zeros(0))
    return bytes(TYPESTORE.serialize_cdr(msg, "sensor_msgs/msg/JointState"))


def test_wrong_types_corrupt_and_truncated_bags_give_clear_errors(tmp_path):
    from blade_analysis.offline import analyze_bag

    bag = tmp_path / "wrong"
    with BagWriter(bag) as w:
        w.add_topic(TOPIC, "std_msgs/msg/Float64")
        Float64 = TYPESTORE.types["std_msgs/msg/Float64"]
        w.write(TOPIC, 1, bytes(TYPESTORE.serialize_cdr(Float64(data=1.0), "std_msgs/msg/Float64")))
    with pytest.raises(BagError, match="has type std_msgs/msg/Float64, expected"):
        analyze_bag(bag)
    good = tmp_path / "good"
    with BagWriter(good) as w:
        w.add_topic(TOPIC, "sensor_msgs/msg/JointState")
        for k in range(1, 3001):
            w.write(TOPIC, k * 1_000_000, _joint_state(k))
    mcap = next(good.glob("*.mcap"))
    data = bytearray(mcap.read_bytes())
    corrupt = tmp_path / "corrupt"
    shutil.copytree(good, corrupt)
    blob = bytearray(data)
    at = bytes(blob).index(_joint_state(1500))                     # inside a chunk's records
    blob[at: at + 64] = b"\xff" * 64                                # a damaged chunk
    (corrupt / mcap.name).write_bytes(bytes(blob))
    truncated = tmp_path / "truncated"
    shutil.copytree(good, truncated)
    (truncated / mcap.name).write_bytes(bytes(data[: len(data) // 3]))
    for broken in (corrupt, truncated):
        with pytest.raises(BagError):
            analyze_bag(broken, channels=("channel_0",))


def test_offline_analysis_streams_the_bag(tmp_path):
    """Peak memory of analyze_bag does not grow with the bag (the point buffer is capped)."""
    import tracemalloc

    from blade_analysis.offline import analyze_bag
    from blade_analysis.points import PointSettings

    names = ["tip_twist", "tip_flap", "tip_lag", "root_pitch", "airspeed"]
    peaks = []
    for seconds in (20, 60):
        bag = tmp_path / f"bag{seconds}"
        with BagWriter(bag) as w:
            w.add_topic(TOPIC, "sensor_msgs/msg/JointState")
            for k in range(1, seconds * 1000 + 1):
                w.write(TOPIC, k * 1_000_000, _channels_message(
                    k, names, [1e-3 * np.sin(k * 0.1), 0.0, 0.0, 0.0, 15.0]))
        settings = PointSettings(channels=tuple(names[:4]), max_point_duration=5.0)
        tracemalloc.start()
        report = analyze_bag(bag, point_settings=settings, channels=names[:4])
        peaks.append(tracemalloc.get_traced_memory()[1])
        tracemalloc.stop()
        assert report["received"] == seconds * 1000
    assert peaks[1] < 1.5 * peaks[0], peaks


def test_expanded_samples_are_the_serializer_bytes_and_bulk_writes_the_same_bag(tmp_path, rng):
    """JointStateEncoder gives the rosbags serializer's bytes; BagWriter.write_many gives the
    bag that one write per message gives (the same file, byte for byte, chunks included)."""
    from blade_analysis.bag import TYPESTORE, JointStateEncoder

    names = ["tip_lag", "tip_flap", "root_pitch", "strain_flap_r0.04"]
    encoder = JointStateEncoder(names)
    values = rng.normal(size=(300, len(names)))
    stamps = 5 * 10**9 + np.arange(300) * 1_000_000
    encoded = encoder.encode(stamps, values)
    for k in (0, 7, 299):
        msg = TYPESTORE.deserialize_cdr(encoded[k], "sensor_msgs/msg/JointState")
        assert list(msg.name) == names and np.array_equal(msg.position, values[k])
        assert msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec == stamps[k]
        assert bytes(TYPESTORE.serialize_cdr(msg, "sensor_msgs/msg/JointState")) == encoded[k]
    files = []
    for mode in ("one_by_one", "bulk"):
        bag = tmp_path / mode / "bag"
        bag.parent.mkdir()
        with BagWriter(bag) as writer:
            writer.add_topic(TOPIC, "sensor_msgs/msg/JointState", [qos_record()])
            for block in range(40):        # 12 000 messages: the 1 MiB chunks are cut inside
                t = stamps + block * 300_000_000
                if mode == "bulk":
                    writer.write_many(TOPIC, t, encoder.encode_array(t, values + block))
                else:
                    for stamp, data in zip(t.tolist(), encoder.encode(t, values + block)):
                        writer.write(TOPIC, stamp, data)
        files.append(next(bag.glob("*.mcap")).read_bytes())
    assert len(files[0]) > 2**21 and files[0] == files[1]


def _small_bag(path, storage="mcap", n=1000):
    with BagWriter(path, storage=storage, chunk_duration=0.2) as writer:
        writer.add_topic(TOPIC, "sensor_msgs/msg/JointState", [qos_record()])
        for k in range(1, n + 1):
            writer.write(TOPIC, k * 1_000_000, _joint_state(k))
    return path


def test_recover_handles_a_file_cut_anywhere(tmp_path):
    """A kill can leave the file cut at any byte: inside the header, a schema, the first chunk,
    any later one. Every cut gives either a clear BagError (nothing usable yet) or a bag whose
    messages are a prefix of what was written, on the unbroken grid, never a traceback."""
    mcap = next(_small_bag(tmp_path / "src").glob("*.mcap"))
    blob = mcap.read_bytes()
    recovered = []
    for i, cut in enumerate([*range(0, 200, 11), *range(200, len(blob), 3989)]):
        damaged = tmp_path / f"cut{i}"
        damaged.mkdir()
        (damaged / "cut.mcap").write_bytes(blob[:cut])
        try:
            summary = recover(damaged)
        except BagError as exc:
            assert "nothing to recover" in str(exc) or "wrote nothing" in str(exc) or \
                "not an mcap file" in str(exc), (cut, exc)
            recovered.append(-1)
            continue
        n = summary["total"]
        if n:
            stamps = read_measurements(summary["output"]).stamps
            np.testing.assert_allclose(stamps, np.arange(1, n + 1) * 1e-3)
        recovered.append(n)
    assert recovered == sorted(recovered)                    # more file, never fewer messages
    assert 0 in recovered                                    # cut inside the first data chunk:
    assert max(recovered) >= 800                             # the topic, no message yet


def test_a_flipped_bit_is_caught_by_the_chunk_crc(tmp_path):
    bag = _small_bag(tmp_path / "bag")
    assert check_chunks(bag) == []
    mcap = next(bag.glob("*.mcap"))
    blob = bytearray(mcap.read_bytes())
    blob[len(blob) // 2] ^= 0x10                             # one bit, inside a chunk's records
    mcap.write_bytes(bytes(blob))
    damaged = check_chunks(bag)
    assert len(damaged) == 1 and "fails its CRC check" in damaged[0].describe()
    with pytest.raises(BagError, match=r"damaged chunk.*chunk \d+ \(byte \d+, bag time"):
        analyze_bag(bag)
    with pytest.raises(BagError, match="fails its CRC check"):
        read_measurements(bag)
    summary = recover(bag, tmp_path / "sound")
    assert summary["damaged_chunks"] == [damaged[0].describe()]
    assert 500 < summary["total"] < 1000                     # the sound chunks, nothing else
    assert check_chunks(tmp_path / "sound") == []


KILLED_WRITER = """
import os, sys
import numpy as np
from blade_analysis.bag import BagWriter, JointStateEncoder
writer = BagWriter(sys.argv[1], storage=sys.argv[2])
writer.add_topic("/blade/measurements", "sensor_msgs/msg/JointState")
stamps = np.arange(1, int(sys.argv[3]) + 1, dtype=np.int64) * 1_000_000
rows = np.random.default_rng(1).normal(size=(stamps.size, 3))
encoder = JointStateEncoder(["root_pitch", "tip_twist", "tip_flap"])
for block in range(0, stamps.size, 100):     # the way the recorder writes expanded blocks
    writer.write_many("/blade/measurements", stamps[block:block + 100],
                      encoder.encode_array(stamps[block:block + 100], rows[block:block + 100]))
os.kill(os.getpid(), 9)
"""


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_a_writer_killed_mid_run_loses_at_most_its_open_chunk(tmp_path, storage):
    import subprocess
    import sys

    bag = tmp_path / "killed"
    subprocess.run([sys.executable, "-c", KILLED_WRITER, str(bag), storage, "2750"], check=False)
    assert not (bag / "metadata.yaml").exists()
    summary = recover(bag)
    n = summary["messages"][TOPIC]
    assert 2750 - 500 <= n < 2750                            # ≤ 0.5 s of 1 kHz data lost
    data = read_measurements(summary["output"])
    np.testing.assert_allclose(data.stamps, np.arange(1, n + 1) * 1e-3)
