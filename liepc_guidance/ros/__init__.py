"""The ROS 2 layer.

Nodes, their runtime, parameters, conversions and the tools that talk DDS: thin adapters
around the core.
"""
