"""Lie-derivative nonlinear predictive guidance for fixed-wing UAVs (ROS 2 Jazzy)."""
