"""ROS 2 adapters of blade_analysis."""
