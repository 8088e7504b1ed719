"""What every bag of this project shares: the Jazzy type store, the topic names, QoS records
and the JointState encoder of the per-sample topic (rosbags; no rclpy)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore

from blade_sim.interface import MEASUREMENT_BLOCKS, MEASUREMENTS, PROGRAMME_STATUS, matches_topic

from .errors import BagError


MEASUREMENTS_TOPIC = MEASUREMENTS


PROGRAMME_TOPIC = PROGRAMME_STATUS


BLOCKS_TOPIC = MEASUREMENT_BLOCKS


FLOAT64_MULTI_ARRAY = "std_msgs/msg/Float64MultiArray"


TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


def absolute_topic(topic: str) -> str:
    """``blade/measurements`` → ``/blade/measurements`` (bags hold resolved names)."""
    return topic if topic.startswith("/") else "/" + topic


def topic_connections(reader: Reader, topic: str) -> list[Any]:
    """The connections of ``topic`` in a bag: an absolute name as recorded, or a relative name
    of the rig's interface (``blade/measurements``), found in whichever one namespace the bag
    holds it (``/blade/measurements``, ``/rig1/blade/measurements``).

    Raises
    ------
    BagError
        A relative name that matches topics of several namespaces.
    """
    found = [c for c in reader.connections if matches_topic(c.topic, topic)]
    names = sorted({c.topic for c in found})
    if len(names) > 1:
        raise BagError(f"the bag holds {topic} in several namespaces ({', '.join(names)}); "
                       "name one")
    return found


def qos_record(reliable: bool = True, depth: int = 200, transient_local: bool = False) -> Qos:
    """A rosbags QoS record (what rosbag2 stores as the offered QoS of a topic)."""
    return Qos(QosHistory.KEEP_LAST, depth,
               QosReliability.RELIABLE if reliable else QosReliability.BEST_EFFORT,
               QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
               QosTime(0, 0), QosTime(0, 0), QosLiveliness.AUTOMATIC, QosTime(0, 0), False)


JOINT_STATE_TYPE = "sensor_msgs/msg/JointState"


class JointStateEncoder:
    """The CDR bytes of ``sensor_msgs/JointState`` samples that share one channel list: what a
    recorder writes to make every sample of a measurement block a message of its own (so that
    PlotJuggler or Foxglove can plot each channel against time), without a serializer call per
    sample. A template message fixes the layout; each sample patches its stamp and positions
    into a copy (tested equal to the rosbags serializer, byte for byte)."""

    def __init__(self, names: Sequence[str], frame_id: str = "blade_root") -> None:
        msgtype = TYPESTORE.types[JOINT_STATE_TYPE]
        header = TYPESTORE.types["std_msgs/msg/Header"]
        stamp = TYPESTORE.types["builtin_interfaces/msg/Time"]
        empty = np.zeros(0)
        self.width = len(names)
        template = TYPESTORE.serialize_cdr(
            msgtype(header=header(stamp=stamp(sec=0, nanosec=0), frame_id=frame_id),
                    name=list(names), position=np.zeros(self.width), velocity=empty,
                    effort=empty), JOINT_STATE_TYPE)
        self._template = np.frombuffer(bytes(template), dtype=np.uint8)
        # positions end right before the (empty) velocity and effort counts; the stamp follows
        # the 4-byte encapsulation header
        self._positions = self._template.size - 8 - 8 * self.width

    def encode(self, stamps_ns: np.ndarray, values: np.ndarray) -> list[bytes]:
        """One message per row of ``values`` [K, channels], stamped ``stamps_ns`` [K]."""
        return [row.tobytes() for row in self.encode_array(stamps_ns, values)]

    def encode_array(self, stamps_ns: np.ndarray, values: np.ndarray) -> np.ndarray:
        """The messages of :meth:`encode` as the rows of one uint8 array [K, length]."""
        count = int(np.asarray(stamps_ns).size)
        rows = np.tile(self._template, (count, 1))
        sec, nsec = np.divmod(np.asarray(stamps_ns, dtype=np.int64), 1_000_000_000)
        rows[:, 4:8] = sec.astype("<i4").view(np.uint8).reshape(count, 4)
        rows[:, 8:12] = nsec.astype("<u4").view(np.uint8).reshape(count, 4)
        data = np.ascontiguousarray(values, dtype="<f8").reshape(count, self.width)
        rows[:, self._positions:self._positions + 8 * self.width] = data.view(np.uint8)
        return rows


def qos_from_profile(profile: Any) -> Qos:
    """A rosbags QoS record from an rclpy ``QoSProfile`` (a publisher's offered QoS)."""
    def duration(d: Any) -> QosTime:
        ns = int(getattr(d, "nanoseconds", 0))
        return QosTime(*divmod(ns, 1_000_000_000)) if ns < 2**63 - 1 else QosTime(0, 0)

    return Qos(QosHistory(int(profile.history)), int(profile.depth),
               QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
               duration(profile.deadline), duration(profile.lifespan),
               QosLiveliness(int(profile.liveliness)), duration(profile.liveliness_lease_duration),
               False)


JOINT_STATE = JOINT_STATE_TYPE
