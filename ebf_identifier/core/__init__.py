"""ROS-free numpy core: identifier, integrators, plants, programs, scenarios."""
