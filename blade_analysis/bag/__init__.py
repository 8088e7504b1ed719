"""rosbag2 bags through the ``rosbags`` library (no rclpy; serialized messages come in and go out
as bytes), laid out by job as rosbags' own ``rosbag2/`` package is:

* :mod:`.writer` — :class:`BagWriter`;
* :mod:`.reader` — :func:`bag_info`, :func:`read_measurements`, :func:`iter_measurements`, the
  status records and the programme marks, :func:`read_recording` (all of it in one pass);
* :mod:`.recover` — :func:`recover` a killed recording, :func:`check_chunks`;
* :mod:`.schema` — the type store, topic names, QoS records and the JointState encoder;
* :mod:`.errors` — :class:`BagError`.

The offline analysis of a bag is :mod:`blade_analysis.offline`, beside the stream pipeline.
"""

from .errors import BagError
from .reader import (Measurements, Recording, Skipped, StatusRecord, bag_info, iter_measurements,
                     iter_messages, programme_marks, read_error, read_measurements,
                     read_programme_marks, read_recording, read_status_records, read_statuses)
from .recover import DamagedChunk, check_chunks, recover
from .schema import (BLOCKS_TOPIC, FLOAT64_MULTI_ARRAY, JOINT_STATE, JOINT_STATE_TYPE,
                     MEASUREMENTS_TOPIC, PROGRAMME_TOPIC, TYPESTORE, JointStateEncoder,
                     absolute_topic, qos_from_profile, qos_record, topic_connections)
from .writer import BagWriter

__all__ = ["BLOCKS_TOPIC", "FLOAT64_MULTI_ARRAY", "JOINT_STATE", "JOINT_STATE_TYPE",
           "MEASUREMENTS_TOPIC", "PROGRAMME_TOPIC", "TYPESTORE", "BagError", "BagWriter",
           "DamagedChunk", "JointStateEncoder", "Measurements", "Recording", "Skipped", "StatusRecord", "absolute_topic",
           "bag_info", "check_chunks", "iter_measurements", "iter_messages", "qos_from_profile",
           "programme_marks", "qos_record", "read_error", "read_measurements",
           "read_programme_marks", "read_recording", "read_status_records", "read_statuses", "recover", "topic_connections"]
