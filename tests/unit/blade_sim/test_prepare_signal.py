"""A SIGINT while a node prepares (loads or compiles its kernels, before rclpy.init) ends it
with status 0 and one line, also when the main thread is inside native code that does not
return for a long time (LLVM compiling a kernel on a slow machine): the signal watcher of
blade_sim.ros.interfaces ends the process itself after STOP_GRACE s."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

from waiting import FAILSAFE

CHILD = """
import threading

import numpy as np
from blade_sim.ros.interfaces import _prepare

def native_for_a_long_time():
    matrix = np.random.default_rng(0).random((4000, 4000))
    # said from another thread once the main thread is inside LAPACK (which frees the GIL)
    threading.Timer(0.5, lambda: print("ready", flush=True)).start()
    np.linalg.svd(matrix)                     # tens of seconds to minutes, in native code
    print("finished", flush=True)

raise SystemExit(_prepare(native_for_a_long_time, "prepare_test", False) or 0)
"""


def test_sigint_inside_native_code_ends_the_preparation_cleanly():
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-c", CHILD], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    try:
        assert proc.stdout is not None
        first = proc.stdout.readline()                 # blocks until the child is ready
        assert first.strip() == "ready", first
        proc.send_signal(signal.SIGINT)
        out, _ = proc.communicate(timeout=FAILSAFE)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 0, out
    assert "prepare_test: SIGINT while loading the simulation kernels; stopped" in out, out
    assert "finished" not in out and "Traceback" not in out, out   # ended inside LAPACK
