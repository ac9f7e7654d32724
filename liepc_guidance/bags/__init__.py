"""rosbag2 bags.

Writer, reader (two independent decoders) and the analysis of a recorded flight. ROS-free:
the rosbags library, not rclpy.
"""
