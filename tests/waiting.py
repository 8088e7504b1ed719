"""How a test waits: for an event, polled, with a failsafe of wall time (tests/README.md).

``wait_until`` polls a condition and fails only after :data:`FAILSAFE` wall seconds, naming
what it waited for and how far things got; ``deliberate_delay`` is a delay made on purpose (a
random moment for a signal). Nodes in the test's own process wait with
:meth:`blade_sim.ros.harness.RosHarness.wait_for`, which has the same failsafe.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable


#: Wall seconds a wait may take before it fails: a failsafe against a hang, generous for a
#: machine three times slower than a developer's (BLADE_TUNNEL_FAILSAFE overrides), as the
#: in-process harness's (blade_sim.ros.harness.FAILSAFE).
FAILSAFE = float(os.environ.get("BLADE_TUNNEL_FAILSAFE", "240"))


def wait_until(predicate: Callable[[], object], what: str, *, failsafe: float | None = None,
               progress: Callable[[], str] | None = None, period: float = 0.1) -> None:
    """Poll ``predicate`` until it is true; after ``failsafe`` wall seconds fail, naming what
    was awaited and how far things got (``progress()``). The poll period is the only sleep a
    test makes (tests/README.md)."""
    limit = FAILSAFE if failsafe is None else failsafe
    start = time.monotonic()
    while not predicate():
        if time.monotonic() - start > limit:
            state = f"; {progress()}" if progress is not None else ""
            raise AssertionError(f"waited {time.monotonic() - start:.0f} s of wall time for "
                                 f"{what}{state}")
        time.sleep(period)


def deliberate_delay(seconds: float) -> None:
    """A wall-clock delay made on purpose (e.g. a random moment at which a signal lands).
    What the test asserts must hold whatever the delay; waiting *for* something is
    :func:`wait_until`."""
    time.sleep(seconds)
