"""ROS 2 environment defaults shared by every node and command-line tool.

ROS 2 Jazzy discovers peers with DDS multicast on every network interface unless told
otherwise. This project runs simulations, benchmarks and tests on developer machines and on
CI, where traffic must never leave the machine, so every entry point calls
:func:`ensure_localhost_discovery` before it imports or initialises ``rclpy``. A value the
user set explicitly (for example ``SUBNET`` to fly with a real ground station) is kept.

On this machine the nodes talk UDP over loopback, not Fast DDS's shared memory
(:func:`use_loopback_udp_transport`, docs/RELIABILITY.md "DDS transport"): with shared
memory a peer joining, or a peer's port reopened, held every publish of the process (the
guidance's ``cmd`` included) for up to ~330 ms.
"""

import os
from pathlib import Path

DISCOVERY_RANGE_VARIABLE = "ROS_AUTOMATIC_DISCOVERY_RANGE"
"""The Jazzy variable that bounds automatic DDS discovery."""

DEFAULT_DISCOVERY_RANGE = "LOCALHOST"
"""Discovery range used unless the user chose one: loopback only."""

TRANSPORT_VARIABLE = "LIEPC_DDS_TRANSPORT"
"""``udp`` (default): UDP on 127.0.0.1 only, no shared memory; ``shm``: rmw_fastrtps's own
LOCALHOST transports (shared memory and UDP), as before."""

PROFILES_VARIABLES = ("FASTRTPS_DEFAULT_PROFILES_FILE", "FASTDDS_DEFAULT_PROFILES_FILE")
"""Fast DDS's XML profile variables: a profile the user gave wins over ours."""

UDP_PROFILE = Path("dds") / "fastdds_udp_loopback.xml"
"""The loopback UDP profile, relative to the package's ``config`` folder."""


def ensure_localhost_discovery() -> None:
    """Restrict DDS discovery to this machine unless the user set a range.

    Sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` in ``os.environ`` when the variable is
    unset or empty, then :func:`use_loopback_udp_transport`. The RMW reads the variables
    when a context is initialised, and child processes inherit them, so call this before
    ``rclpy.init()`` and before starting nodes as subprocesses.
    """
    if not os.environ.get(DISCOVERY_RANGE_VARIABLE):
        os.environ[DISCOVERY_RANGE_VARIABLE] = DEFAULT_DISCOVERY_RANGE
    use_loopback_udp_transport(os.environ)


def use_loopback_udp_transport(environ, profile: Path | None = None) -> bool:
    """Make ``LOCALHOST`` discovery use UDP on 127.0.0.1 without shared memory.

    rmw_fastrtps 8.4 adds the shared-memory transport to every ``LOCALHOST`` participant,
    whatever an XML profile says; only ``SYSTEM_DEFAULT`` takes the transports from the
    profile. So with range ``LOCALHOST``, Fast DDS (the default RMW), no profile of the
    user's and ``LIEPC_DDS_TRANSPORT`` unset or ``udp``, this sets the range to
    ``SYSTEM_DEFAULT`` and the profile file to ``config/dds/fastdds_udp_loopback.xml``
    (loopback only, no multicast: still this machine only). Anything else is left as it
    is. Returns True if it changed ``environ``.
    """
    if environ.get(DISCOVERY_RANGE_VARIABLE) != DEFAULT_DISCOVERY_RANGE:
        return False
    choice = environ.get(TRANSPORT_VARIABLE, "udp") or "udp"
    if choice not in ("udp", "shm"):
        raise ValueError(f"{TRANSPORT_VARIABLE}={choice!r}: expected 'udp' or 'shm'")
    if choice == "shm" or any(environ.get(v) for v in PROFILES_VARIABLES):
        return False
    if environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp") not in ("rmw_fastrtps_cpp",
                                                                      "rmw_fastrtps_dynamic_cpp"):
        return False
    if profile is None:
        from liepc_guidance.share import config_dir
        profile = config_dir() / UDP_PROFILE
    if not profile.is_file():   # never SYSTEM_DEFAULT without the profile (multicast, all NICs)
        return False
    environ[PROFILES_VARIABLES[0]] = str(profile)
    environ[DISCOVERY_RANGE_VARIABLE] = "SYSTEM_DEFAULT"
    return True
