"""A SIGINT while a node prepares (loads or compiles its kernels, before rclpy.init) ends it
with status 0 and one line, also when the main thread is inside native code that does not
return for a long time (LLVM compiling a kernel on a slow machine) or is running a Python
callback of native code (numba's object-cache notification, called by LLVM through ctypes,
where an exception raised by a signal handler is printed as "Exception ignored" and
swallowed): the signal watcher of blade_sim.ros.interfaces ends the process itself.
CI on the 2026-12-20 submission failed on exactly that traceback."""

from __future__ import annotations

import os
import signal
import subprocess
import sys

import pytest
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


CHILD_IN_CALLBACK = """
import ctypes
import ctypes.util
import time

from blade_sim.ros.interfaces import _prepare

libc = ctypes.CDLL(ctypes.util.find_library("c"))
COMPARE = ctypes.CFUNCTYPE(ctypes.c_int, ctypes.POINTER(ctypes.c_int), ctypes.POINTER(ctypes.c_int))
calls = 0

def slow_compare(a, b):
    global calls
    calls += 1
    if calls == 1:
        print("ready", flush=True)
    time.sleep(0.001)                       # the main thread is in this callback most of the time
    return a[0] - b[0]

def native_calling_back_for_a_long_time():
    values = (ctypes.c_int * 100_000)(*range(100_000, 0, -1))
    libc.qsort(values, len(values), ctypes.sizeof(ctypes.c_int), COMPARE(slow_compare))
    print("finished", flush=True)           # about 30 min of callbacks: never reached

raise SystemExit(_prepare(native_calling_back_for_a_long_time, "prepare_test", False) or 0)
"""


@pytest.mark.parametrize("child", [CHILD, CHILD_IN_CALLBACK], ids=["in_lapack", "in_ctypes_callback"])
def test_sigint_while_preparing_ends_the_preparation_cleanly(child):
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-c", child], env=env, stdout=subprocess.PIPE,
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
    assert "finished" not in out, out                    # ended inside the native call
    assert "Traceback" not in out and "Exception ignored" not in out, out
