"""blade_analysis: the signal analyzer, flutter and limit-cycle metrics, recording and replay.

Populated by the analysis and recording issues; the package is installed now so that the ROS
package layout (ament marker, package.xml) is complete.
"""
