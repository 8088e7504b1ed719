"""blade_excitation: the pitch cam, the shake table and the test programme.

The pure core (:mod:`blade_excitation.waveforms`) imports no rclpy.
"""

from .waveforms import Burst, Constant, LinearSweep, LogSweep, Sine, Step, Sum

__all__ = ["Burst", "Constant", "LinearSweep", "LogSweep", "Sine", "Step", "Sum"]
