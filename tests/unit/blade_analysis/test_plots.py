"""Every analysis plot writes a PNG (headless) from realistic inputs."""

from __future__ import annotations

import math

import numpy as np

from blade_analysis import plots
from blade_analysis.modal import Mode
from blade_analysis.tracking import track_modes


def test_every_plot_writes_a_png(tmp_path):
    fs = 1000.0
    t = np.arange(4000) / fs
    twist = 0.02 * np.exp(-0.5 * t) * np.sin(2 * math.pi * 15 * t)
    flap = 0.004 * np.exp(-0.5 * t) * np.sin(2 * math.pi * 15 * t + 0.4)
    shape = np.array([1.0, 0.3])
    points = [(u, [Mode(10 + 0.1 * u, 0.05, 0.01, 0.002, shape, 6),
                   Mode(19 - 0.2 * u, 0.04 + 0.001 * u, 0.01, 0.002, shape[::-1], 6)])
              for u in (10.0, 12.0, 14.0)]
    tracks = track_modes(points)
    out = [plots.plot_vg_vf_measured(tracks, tmp_path / "vg.png",
                                     theory=(np.array([10.0, 14.0]), np.array([[11, 18], [11.4, 16]]),
                                             np.array([[0.05, 0.05], [0.05, 0.06]])),
                                     predictions={"zw": 20.0, "damping": None}),
           plots.plot_psd_peaks({"tip_twist": twist, "tip_flap": flap}, fs, tmp_path / "psd.png"),
           plots.plot_phase_plane(twist, fs, tmp_path / "phase.png", channel="tip_twist",
                                  other=flap, other_channel="tip_flap"),
           plots.plot_poincare(np.sin(np.arange(200)), tmp_path / "poincare.png"),
           plots.plot_bifurcation([(9.5, np.array([0.01, 0.012])), (10.5, np.array([0.02]))],
                                  tmp_path / "bif.png", channel="root_pitch"),
           plots.plot_spectrogram(twist, fs, tmp_path / "spec.png", channel="tip_twist"),
           plots.plot_time_history(t, {"tip_twist": twist, "tip_flap": flap}, tmp_path / "th.png",
                                   markers=[1.0])]
    for path in out:
        assert path.stat().st_size > 5000, path
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
