"""The launch-free test harness lives in the package (the campaign runner uses it too)."""

from blade_sim.ros.harness import RosHarness

__all__ = ["RosHarness"]
