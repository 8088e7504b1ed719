"""Calibrated mode uncertainty (issue 15, part 1): the 90 % intervals of identified modes hold
the true frequency and damping about 90 % of the time.

Over the 3 modes of 60 noisy decays (matrix pencil) and 20 (ERA), seeds 500 on
(blade_analysis.synthetic.three_mode_decay). The binomial standard deviation of a coverage of
0.9 over 180 modes is 0.022: the test allows 0.84-0.97. The scatter over model orders alone,
the uncertainty reported before, covered 73 % (the second test holds that it is overconfident,
so that the bootstrap is what makes the difference).
"""

from __future__ import annotations

import pytest

from blade_analysis.synthetic import mode_interval_coverage

# CPU-bound for tens of seconds: on the ros2 CLI tests' worker (pytest-xdist --dist loadgroup),
# never beside their `ros2 topic hz` measurement of a real-time rig, which needs a free core
pytestmark = pytest.mark.xdist_group("ros2cli")


@pytest.mark.parametrize("method, trials", [("mp", 60), ("era", 20)])
def test_ninety_percent_intervals_cover_about_ninety_percent(method, trials):
    c = mode_interval_coverage(method, trials)
    assert 0.84 <= c["frequency"] <= 0.97, c
    assert 0.84 <= c["damping"] <= 0.97, c


def test_the_scatter_over_orders_alone_is_overconfident():
    c = mode_interval_coverage("mp", 30, bootstrap=0)
    assert c["frequency"] < 0.84 or c["damping"] < 0.84, c
