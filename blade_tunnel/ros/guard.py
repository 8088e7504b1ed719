"""A campaign's rig is its own: other nodes on its topics, found in the ROS graph.

A lab shares a ROS domain (benches, a colleague's simulator, a replay on a laptop). A node that
is not one of the campaign's and *publishes* on one of its rig's topics (a second simulator's
clock, samples and airspeed; another programme's commands) or *subscribes* where the rig counts
its subscribers before it starts (``excitation/command``, the measurement topics: a stray
reader would be taken for the recorder) would corrupt the run. The runner refuses to start
beside one (:func:`intruders` before the nodes start; exit 2, nothing recorded) and stops a run
cleanly when one appears (the reason in the report). Other subscribers — a ``ros2 topic echo``
watching the run — are harmless and only listed (:func:`watchers`).

Who is "ours": an endpoint of the runner's process or of one of its node processes (Fast DDS
writes the process id into each participant's GUID); where the DDS does not say, a node named
``<namespace>/{campaign, simulator, excitation, analyzer, recorder}`` that holds one endpoint of
that name on the topic.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from blade_sim.interface import (AIRSPEED, AIRSPEED_SETPOINT, EVENTS, EXCITATION_COMMAND,
                                 FLUTTER, MEASUREMENT_BLOCKS, MEASUREMENTS, METRICS, POINTS,
                                 PROGRAMME_STATUS, PSD, RECEIPTS, RECORDER_STATUS, rig_clock)

__all__ = ["RIG_NODES", "Endpoint", "intruders", "qualified", "rig_topics", "watchers"]

#: The nodes a campaign starts (their names; the namespace is the campaign's).
RIG_NODES = ("campaign", "simulator", "excitation", "analyzer", "recorder")
#: Topics whose subscriber count a node of the rig waits for before it starts.
_COUNTED = (EXCITATION_COMMAND, MEASUREMENTS, MEASUREMENT_BLOCKS)
_RELATIVE = (MEASUREMENTS, MEASUREMENT_BLOCKS, EVENTS, AIRSPEED, AIRSPEED_SETPOINT,
             EXCITATION_COMMAND, PROGRAMME_STATUS, METRICS, PSD, POINTS, FLUTTER,
             RECORDER_STATUS, RECEIPTS)


def qualified(namespace: str, name: str) -> str:
    """A relative name resolved in ``namespace`` (``/rig1`` + ``tunnel/airspeed``)."""
    return f"{namespace.rstrip('/')}/{name}"


def rig_topics(namespace: str) -> list[str]:
    """Every topic of a rig in ``namespace``, resolved, with its clock."""
    return [qualified(namespace, t) for t in _RELATIVE] + [rig_clock(namespace)]


@dataclass(frozen=True)
class Endpoint:
    """One publisher or subscription of the ROS graph on a rig topic."""

    node: str            # fully qualified node name, /rig1/simulator
    topic: str
    kind: str            # "publishes" or "subscribes to"
    pid: int | None = None

    def line(self, domain: int) -> str:
        who = self.node if self.pid is None else f"{self.node}, pid {self.pid}"
        return f"another node ({who}) {self.kind} {self.topic} in ROS domain {domain}"


def _endpoints(node: Any, topics: list[str]) -> list[tuple[Endpoint, int | None]]:
    found = []
    for topic in topics:
        for kind, infos in (("publishes", node.get_publishers_info_by_topic(topic)),
                            ("subscribes to", node.get_subscriptions_info_by_topic(topic))):
            for info in infos:
                # (DDS can list an endpoint before its node's name: rmw says "_NODE_NAME_UNKNOWN_")
                fqn = ("a node not yet named" if "UNKNOWN" in info.node_name
                       else qualified(info.node_namespace, info.node_name))
                low = _fastdds_pid_bits(bytes(info.endpoint_gid))
                found.append((Endpoint(fqn, topic, kind), low))
    return found


def _foreign(node: Any, namespace: str, own_pids: set[int]) -> list[Endpoint]:
    """Endpoints on the rig's topics that are not the runner's: of a process not among
    ``own_pids`` where the DDS names the process, else of a node not named as one of ours or a
    second endpoint of one of our names on one topic."""
    names = {qualified(namespace, n) for n in RIG_NODES}
    lows = {p & 0xFFFF for p in own_pids}
    found = _endpoints(node, rig_topics(namespace))
    per_name = Counter((e.node, e.topic, e.kind) for e, _low in found)
    out = []
    for endpoint, low in found:
        if low is not None:
            if low not in lows:      # (its process looked up only for a foreign endpoint)
                out.append(replace(endpoint, pid=_live_pid(low)))
        elif endpoint.node not in names or per_name[(endpoint.node, endpoint.topic,
                                                     endpoint.kind)] > 1:
            out.append(endpoint)
    return out


def intruders(node: Any, namespace: str, own_pids: set[int]) -> list[Endpoint]:
    """Foreign endpoints that would corrupt the run: publishers on any rig topic, and
    subscribers where the rig counts its subscribers (``own_pids``: the runner's process and
    its node processes)."""
    counted = {qualified(namespace, t) for t in _COUNTED}
    return [e for e in _foreign(node, namespace, own_pids)
            if e.kind == "publishes" or e.topic in counted]


def watchers(node: Any, namespace: str, own_pids: set[int]) -> list[Endpoint]:
    """Foreign subscribers that do not change the run (a ``ros2 topic echo``)."""
    bad = set(intruders(node, namespace, own_pids))
    return [e for e in _foreign(node, namespace, own_pids) if e not in bad]


def _fastdds_pid_bits(gid: bytes) -> int | None:
    """The low 16 bits of a Fast DDS endpoint's process id (vendor 01.0f in bytes 0-1 of the
    GUID prefix, the pid's low 16 bits in bytes 4-5), None for another DDS."""
    if len(gid) < 6 or gid[:2] != b"\x01\x0f":
        return None
    return gid[4] | gid[5] << 8


def _live_pid(low: int | None) -> int | None:
    """The one live process of this host whose pid has these low bits (None: none or many)."""
    if low is None:
        return None
    try:
        fits = [int(p.name) for p in Path("/proc").iterdir()
                if p.name.isdigit() and int(p.name) & 0xFFFF == low]
    except OSError:
        return None
    return fits[0] if len(fits) == 1 else None
