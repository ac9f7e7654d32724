"""Where the package's data files are: ``config/`` (parameters, missions, airframes).

ROS-free, so the core's tools and the nodes find the same files: the installed
``share/liepc_guidance/config`` (ament index, as ``ros2 run`` users have it), else the
checkout's ``config/`` (a source tree or an editable install), else ``sys.prefix/share``.
"""

from __future__ import annotations

import sys
from pathlib import Path

PACKAGE = "liepc_guidance"


def config_dir() -> Path:
    """The package's ``config`` folder (see the module docstring for the search order)."""
    try:
        from ament_index_python.packages import get_package_share_directory
        path = Path(get_package_share_directory(PACKAGE)) / "config"
        if path.is_dir():
            return path
    except (ImportError, LookupError, ValueError, OSError):  # OSError: AMENT_PREFIX_PATH unset
        pass
    checkout = Path(__file__).resolve().parent.parent / "config"
    if checkout.is_dir():
        return checkout
    return Path(sys.prefix) / "share" / PACKAGE / "config"


def airframes_dir() -> Path:
    """The folder of the shipped airframe files (``config/airframes``)."""
    return config_dir() / "airframes"


def airframe(name_or_file: str):
    """The :class:`~liepc_guidance.core.airframe.Airframe` named (shipped) or in a file.

    Raises :class:`~liepc_guidance.core.airframe.AirframeError` naming what is wrong.
    """
    from liepc_guidance.core.airframe import find_airframe, load_airframe
    return load_airframe(find_airframe(name_or_file, airframes_dir()))
