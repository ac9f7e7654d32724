"""Kinematic fixed-wing plant: the core integrator (``plant``) and its ROS node."""
