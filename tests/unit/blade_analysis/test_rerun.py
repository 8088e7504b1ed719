"""`bag rerun` refuses a bag it cannot rerun, with one line and status 2."""

from __future__ import annotations

import pytest

from blade_analysis.bag import BagError, BagWriter, qos_record
from blade_tunnel.rerun import rerun_bag
from blade_tunnel.cli import main


def test_a_bag_without_the_rig_configuration_cannot_be_rerun(tmp_path, capsys):
    bag = tmp_path / "no_events"
    with BagWriter(bag) as writer:
        writer.add_topic("/tunnel/airspeed", "std_msgs/msg/Float64", [qos_record()])
        writer.write("/tunnel/airspeed", 1, b"\x00\x01\x00\x00" + bytes(8))
    with pytest.raises(BagError, match="no rig configuration"):
        rerun_bag(bag)
    assert main(["bag", "rerun", str(bag)]) == 2
    err = capsys.readouterr().err
    assert "no rig configuration" in err and "Traceback" not in err
