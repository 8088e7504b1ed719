"""blade_sim: the Tang & Dowell (1993) rig — blade, root, tunnel and instruments.

The numerical core (everything importable from here) imports no rclpy. Units are SI with
angles in radians throughout.

Quick start::

    from blade_sim import load_blade, BladeSystem, OperatingPoint, simulate
    model = load_blade("model_II")
    system = BladeSystem(model, OperatingPoint(airspeed=20.0, setting_angle=0.087))
    result = simulate(system, 2.0, initial_state=system.pluck_state(0.035))
    result.channel("tip_twist")
"""

from .errors import BladeSimError, ParameterError, SimulationError
from .excitation import Excitation
from .integrate import (DivergenceLimits, EnsembleResult, Integrator, SimulationResult, simulate,
                        simulate_ensemble)
from .params import BladeModel, load_blade
from .structure import StructuralModel
from .system import OUTPUT_CHANNELS, BladeSystem, OperatingPoint

__all__ = [
    "BladeModel",
    "BladeSimError",
    "BladeSystem",
    "DivergenceLimits",
    "Excitation",
    "Integrator",
    "OUTPUT_CHANNELS",
    "OperatingPoint",
    "ParameterError",
    "SimulationError",
    "SimulationResult",
    "StructuralModel",
    "load_blade",
    "simulate",
    "simulate_ensemble",
    "EnsembleResult",
]
__version__ = "0.1.0"
