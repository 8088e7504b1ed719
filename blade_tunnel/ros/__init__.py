"""The campaign runner's ROS side: the nodes of a campaign started, followed and stopped."""
