"""ROS 2 adapters of blade_sim (thin nodes around the pure core)."""
