"""The ROS-free guidance core.

Types, models, controller, references, switching, missions, laws and mission supervision.
Imports numpy and the standard library only: never rclpy, nothing from ros/, bags/, tools/.
"""
