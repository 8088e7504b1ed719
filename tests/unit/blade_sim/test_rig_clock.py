"""A node of this suite started in a namespace runs on the namespace's own clock: run_node
adds ``-r /clock:=<ns>/clock`` unless the command line remaps /clock itself (issue 27)."""

from __future__ import annotations

import pytest

from blade_sim.interface import rig_clock
from blade_sim.ros.interfaces import namespace_argument, with_rig_clock


@pytest.mark.parametrize("namespace, clock", [("", "/clock"), ("/", "/clock"),
                                              ("/rigA", "/rigA/clock"),
                                              ("/lab/bench2/", "/lab/bench2/clock")])
def test_the_clock_of_a_namespace(namespace, clock):
    assert rig_clock(namespace) == clock


@pytest.mark.parametrize("argv, namespace", [
    (["sim"], None),
    (["sim", "--ros-args", "-r", "__ns:=/rigA"], "/rigA"),
    (["sim", "--ros-args", "--remap", "__ns:=/rigB", "-p", "a:=1"], "/rigB"),
    (["sim", "--ros-args", "-r", "simulator:__ns:=/rigC"], "/rigC"),
    (["sim", "--ros-args", "-p", "x:=__ns:=/no"], None),            # a parameter, not a remap
    (["sim", "-r", "__ns:=/no"], None),                              # not a ROS argument
])
def test_the_namespace_of_a_command_line(argv, namespace):
    assert namespace_argument(argv) == namespace


def test_a_namespaced_node_gets_the_namespace_clock():
    argv = ["sim", "--ros-args", "-r", "__ns:=/rigA", "-p", "airspeed:=15.0"]
    assert with_rig_clock(argv) == [*argv, "--ros-args", "-r", "/clock:=/rigA/clock"]


@pytest.mark.parametrize("argv", [
    ["sim"],
    ["sim", "--ros-args", "-r", "__ns:=/"],
    ["sim", "--ros-args", "-r", "__ns:=/rigA", "-r", "/clock:=/clock"],   # kept global
    ["sim", "--ros-args", "-r", "__ns:=/rigA", "-r", "/clock:=/shared/clock"],
])
def test_no_clock_remap_without_a_namespace_or_against_the_user(argv):
    assert with_rig_clock(argv) == argv
