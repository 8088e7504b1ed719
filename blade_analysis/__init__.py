"""blade_analysis: the signal analyzer, flutter and limit-cycle metrics, recording and replay.

The methods are pure (no rclpy): spectra, modal identification, mode tracking, flutter
prediction, LCO and motion classes, forced response, the per-point analysis and the stream
pipeline shared by the live analyzer and the offline analysis of a bag, bag I/O. The nodes
(analyzer, recorder, replay) are in :mod:`blade_analysis.ros`.
"""
