"""ROS 2 adapters of blade_excitation."""
