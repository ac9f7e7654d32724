"""ROS 2 environment defaults shared by every node and command-line tool.

ROS 2 Jazzy discovers peers with DDS multicast on every network interface unless told
otherwise. This project runs simulations, benchmarks and tests on developer machines and on
CI, where traffic must never leave the machine, so every entry point calls
:func:`ensure_localhost_discovery` before it imports or initialises ``rclpy``. A value the
user set explicitly (for example ``SUBNET`` to fly with a real ground station) is kept.
"""

import os

DISCOVERY_RANGE_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
"""The Jazzy variable that bounds automatic DDS discovery."""

DEFAULT_DISCOVERY_RANGE = "LOCALHOST"
"""Discovery range used unless the user chose one: loopback only."""


def ensure_localhost_discovery() -> None:
    """Restrict DDS discovery to this machine unless the user set a range.

    Sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` in ``os.environ`` when the variable is
    unset or empty. The RMW reads the variable when a context is initialised, and child
    processes inherit it, so call this before ``rclpy.init()`` and before starting nodes as
    subprocesses.
    """
    if not os.environ.get(DISCOVERY_RANGE_VARIABLE):
        os.environ[DISCOVERY_RANGE_VARIABLE] = DEFAULT_DISCOVERY_RANGE
