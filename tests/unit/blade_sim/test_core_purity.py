"""The cores import no ROS (architecture: thin nodes around a pure core).

Every module of the four packages outside their ``ros/`` subpackages imports without rclpy and
without any package's ``ros/``; the numerical cores also without rosbags and matplotlib. (Which
package may import which: the import-linter contracts in pyproject.toml, run by ./test.sh.)
"""

from __future__ import annotations

import pkgutil
import subprocess
import sys

import blade_analysis
import blade_excitation
import blade_sim
import blade_tunnel

PACKAGES = (blade_sim, blade_excitation, blade_analysis, blade_tunnel)
#: Modules that may read bags (rosbags) or draw (matplotlib), but still no rclpy: the bag I/O
#: (blade_analysis.bag), the offline analysis and the plots of the analysis, and the whole
#: orchestration layer.
BAG_AND_PLOT_PACKAGES = ("blade_tunnel", "blade_analysis.bag")
BAG_AND_PLOT_MODULES = {"blade_analysis.offline", "blade_analysis.plots"}


def _modules() -> list[str]:
    out = []
    for package in PACKAGES:
        out.append(package.__name__)
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            if ".ros" not in info.name and not info.name.endswith((".data", ".warmup")):
                out.append(info.name)
    return out


def _imports_only(modules: list[str], forbidden: tuple[str, ...]) -> None:
    code = ("import sys\n" + "".join(f"import {m}\n" for m in modules)
            + f"bad = [m for m in sys.modules if m.startswith({forbidden!r})"
            + " or m.split('.')[1:2] == ['ros'] and m.split('.')[0].startswith('blade_')]\n"
            + "assert not bad, bad\n")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_no_core_module_imports_rclpy_or_a_ros_subpackage():
    modules = _modules()
    assert {"blade_sim.rig", "blade_sim.interface", "blade_excitation.schedule",
            "blade_tunnel.campaign", "blade_analysis.points", "blade_tunnel.cli"} <= set(modules)
    _imports_only(modules, ("rclpy",))


def test_the_numerical_cores_import_no_rosbags_or_matplotlib():
    _imports_only([m for m in _modules() if m not in BAG_AND_PLOT_MODULES
                   and not m.startswith(BAG_AND_PLOT_PACKAGES)],
                  ("rclpy", "rosbags", "matplotlib"))


#: The orchestration layer sits on top of the three packages and may start the nodes.
ORCHESTRATION = ("blade_tunnel",)


def test_no_core_module_imports_ros_even_inside_a_function():
    """Static check of every import statement (a lazy import inside a function counts too)."""
    import ast
    import importlib.util

    offenders = []
    for name in _modules():
        if name.startswith(ORCHESTRATION):
            continue
        source = importlib.util.find_spec(name).origin
        tree = ast.parse(open(source, encoding="utf-8").read())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                targets = ["." * node.level + (node.module or "")]
            else:
                continue
            for target in targets:
                parts = target.lstrip(".").split(".")
                if parts[0] == "rclpy" or "ros" in parts or target.startswith(".ros"):
                    offenders.append(f"{name}: {target}")
    assert not offenders, offenders
