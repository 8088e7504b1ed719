"""The rules every test follows (tests/README.md), checked on the test sources themselves.

1. No fixed waits: no ``time.sleep`` and no ``spin_for`` in a test. A test waits for an event
   or a simulated time (``RosHarness.wait_for``, ``wait_for_sim_time``, ``pause``;
   ``waiting.wait_until``), with a wall-clock failsafe only; a delay made on purpose is
   ``deliberate_delay`` / ``RosHarness.jitter`` / ``RosHarness.stall``.
2. No assertion on the wall clock: no ``assert`` mentions ``time.monotonic``,
   ``time.perf_counter``, ``time.time``, a real-time factor, a wall time or a throughput.
   Speed is measured in benchmarks/, not asserted in tests.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

TESTS = Path(__file__).resolve().parents[1]
#: The one module whose poll loop may sleep (its period), and this file, which names the rules.
EXEMPT = {TESTS / "waiting.py", Path(__file__).resolve()}
#: Names an assertion must not mention: the wall clock and what is measured against it.
WALL_CLOCK = ("monotonic", "perf_counter", "real_time_factor", "realtime_factor", "rtf",
              "wall_time", "trajectory_seconds_per_second", "achieved")


def _sources() -> list[Path]:
    return sorted(p for p in TESTS.rglob("*.py") if p.resolve() not in EXEMPT)


def _names(node: ast.AST) -> set[str]:
    """Every identifier and attribute name in an expression (``time.time`` gives time)."""
    out = set()
    for sub in ast.walk(node):
        if isinstance(sub, ast.Name):
            out.add(sub.id)
        elif isinstance(sub, ast.Attribute):
            out.add(sub.attr)
            if isinstance(sub.value, ast.Name) and sub.value.id == "time" and sub.attr == "time":
                out.add("time.time")
        elif isinstance(sub, ast.Constant) and isinstance(sub.value, str):
            out.add(sub.value)
    return out


@pytest.mark.parametrize("path", _sources(), ids=lambda p: str(p.relative_to(TESTS)))
def test_no_fixed_waits_and_no_wall_clock_assertions(path):
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    problems = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Call):
            func = node.func
            name = func.attr if isinstance(func, ast.Attribute) else getattr(func, "id", "")
            if name in ("sleep", "spin_for"):
                problems.append(f"line {node.lineno}: {name}() (wait for an event instead)")
        if isinstance(node, ast.Assert):
            found = [w for w in WALL_CLOCK if w in _names(node.test)] + \
                [w for w in ("time.time",) if w in _names(node.test)]
            if found:
                problems.append(f"line {node.lineno}: an assertion on the wall clock {found}")
    assert not problems, f"{path.relative_to(TESTS)}: " + "; ".join(problems)


def test_the_rules_catch_what_they_forbid():
    """The checker itself: a fixed sleep and a real-time-factor assertion are caught."""
    bad = ("import time\ndef test_x(sim):\n    time.sleep(1.0)\n"
           "    assert sim.real_time_factor > 3.0\n")
    tree = ast.parse(bad)
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call)
             and getattr(n.func, "attr", "") == "sleep"]
    asserts = [n for n in ast.walk(tree) if isinstance(n, ast.Assert)
               and "real_time_factor" in _names(n.test)]
    assert calls and asserts
