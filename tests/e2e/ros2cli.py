"""A scratch venv with the project (a normal, non-editable install) and the upstream ROS 2
Jazzy command line from ``../shared/ros2cli-jazzy``, and helpers to run ``ros2`` in it.

The tools are not on the package index; a user's clone has no ``../shared``, and the tests that
need them skip there, saying so.
"""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]
ROS2CLI = REPO.parent / "shared" / "ros2cli-jazzy"
#: Files copied to build the install from (not the checkout's .venv, runs, caches).
_IGNORE = shutil.ignore_patterns(".venv", ".git", "runs", "build", "*.egg-info", "__pycache__",
                                 ".pytest_cache", ".hypothesis", "docs")


@dataclass
class Ros2:
    """The scratch venv and the environment in which ``ros2`` drives the installed nodes."""

    venv: Path
    env: dict[str, str]

    def run(self, *args: str, timeout: float = 60.0, cwd: Path | None = None,
            check: bool = False) -> subprocess.CompletedProcess:
        """``ros2 ARGS`` to completion."""
        result = subprocess.run([str(self.venv / "bin" / "ros2"), *args], env=self.env,
                                cwd=cwd or REPO, capture_output=True, text=True, timeout=timeout)
        if check and result.returncode != 0:
            raise AssertionError(f"ros2 {' '.join(args)} -> {result.returncode}\n"
                                 f"{result.stdout}\n{result.stderr}")
        return result

    def start(self, *args: str, cwd: Path | None = None) -> subprocess.Popen:
        """``ros2 ARGS`` in the background (its own process group)."""
        return subprocess.Popen([str(self.venv / "bin" / "ros2"), *args], env=self.env,
                                cwd=cwd or REPO, stdout=subprocess.PIPE,
                                stderr=subprocess.STDOUT, text=True, start_new_session=True)

    @staticmethod
    def stop(proc: subprocess.Popen, sig: int = signal.SIGINT, timeout: float = 20.0) -> int:
        """Signal the process group (``ros2 run`` does not forward signals) and wait."""
        if proc.poll() is None:
            try:
                os.killpg(proc.pid, sig)
            except ProcessLookupError:
                pass
            try:
                proc.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
        return proc.returncode


def make_ros2_venv(root: Path) -> Ros2:
    """Build the scratch venv under ``root`` (about a minute: the install, the ros2 wheels, and
    the first compilation of the simulator's kernel in that install)."""
    source = root / "source"
    shutil.copytree(REPO, source, ignore=_IGNORE)
    venv = root / "venv"
    clean = {k: v for k, v in os.environ.items()
             if k not in ("LD_LIBRARY_PATH", "_ROS_WHEELS_BOOTSTRAP_COMPLETE", "VIRTUAL_ENV",
                          "PYTHONPATH")}
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True, env=clean)
    subprocess.run([str(venv / "bin" / "python"), "-m", "pip", "install", "--quiet",
                    str(source)], check=True, env=clean)
    subprocess.run([str(ROS2CLI / "install.sh"), str(venv)], check=True, env=clean)
    env = {**clean, "AMENT_PREFIX_PATH": str(venv), "ROS_DISTRO": "jazzy",
           "PATH": f"{venv / 'bin'}:{clean.get('PATH', '')}",
           "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PYTHONUNBUFFERED": "1"}
    # compile the rig's kernels now, into that install's cache (not in the first test)
    subprocess.run([str(venv / "bin" / "python"), "-P", "-m", "blade_sim.warmup", "single"],
                   check=True, env=env, cwd=root)
    return Ros2(venv, env)
