"""The numerical cores import no ROS (architecture: thin nodes around a pure core)."""

from __future__ import annotations

import subprocess
import sys

CORE_MODULES = ["blade_sim", "blade_sim.params", "blade_sim.modes", "blade_sim.structure",
                "blade_sim.aero", "blade_sim.root", "blade_sim.system", "blade_sim.integrate", "blade_sim.kernel",
                "blade_sim.excitation", "blade_sim.polar_fit", "blade_excitation.waveforms"]


def test_core_modules_do_not_import_rclpy():
    code = ("import sys\n" + "".join(f"import {m}\n" for m in CORE_MODULES)
            + "bad = [m for m in sys.modules if m.startswith(('rclpy', 'rosbags', 'matplotlib'))]\n"
            + "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True)
