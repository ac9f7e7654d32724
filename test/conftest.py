"""Session-wide test setup: keep DDS on loopback and give each run its own domain.

This runs at import time, before any test module imports rclpy, and the variables are set
in ``os.environ`` so that nodes started as subprocesses inherit them.

- ``ROS_AUTOMATIC_DISCOVERY_RANGE`` defaults to ``LOCALHOST`` (a value the user set is kept).
- ``ROS_DOMAIN_ID`` is chosen afresh for every test session (``1 + pid % 100``), so two
  runs on one machine, or a run next to ``./scripts/fly``, do not see each other's topics.
  Set ``LIEPC_TEST_DOMAIN_ID`` to force a particular domain.
- ``LIEPC_STATE_DIR`` (the guidance nodes' automatic resume files) is a fresh temporary
  folder of the session unless set.
"""

import os
import tempfile
from pathlib import Path

import pytest

os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
if not os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]:
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ["ROS_DOMAIN_ID"] = os.environ.get("LIEPC_TEST_DOMAIN_ID") or str(1 + os.getpid() % 100)
# Guidance nodes persist their mission by default (resume_file: auto): into a folder of this
# session, never into ~/.ros, and never shared with another session.
os.environ.setdefault("LIEPC_STATE_DIR", tempfile.mkdtemp(prefix="liepc-state-"))

REPO_ROOT = Path(__file__).resolve().parent.parent


def pytest_report_header(config):
    return (
        f"ROS_DOMAIN_ID={os.environ['ROS_DOMAIN_ID']} "
        f"ROS_AUTOMATIC_DISCOVERY_RANGE={os.environ['ROS_AUTOMATIC_DISCOVERY_RANGE']}"
    )


@pytest.fixture(scope="session")
def repo_root() -> Path:
    """The checkout's root folder."""
    return REPO_ROOT
