"""Packaging, install layout and the README/CI contract of liepc_guidance."""

import ast
import importlib.util
import os
import re
import shutil
import subprocess
import sys
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGE = "liepc_guidance"
PYTHON_PACKAGES = ("liepc_guidance", "sim_node")

CONSOLE_SCRIPTS = {
    "guidance_node": "liepc_guidance.ros.guidance_node:main",
    "sim_node": "sim_node.sim_node:main",
    "recorder": "liepc_guidance.ros.recorder:main",
    "mavlink_bridge": "liepc_guidance.ros.mavlink_bridge:main",
    "liepc-mission": "liepc_guidance.ros.mission_cli:main",
    "liepc-bringup": "liepc_guidance.ros.bringup:main",
    "liepc-analyze": "liepc_guidance.bags.analysis:main",
    "liepc-bench": "liepc_guidance.tools.bench:main",
    "liepc-reproduce": "liepc_guidance.tools.reproduce:main",
    "liepc-tune": "liepc_guidance.tools.tuner:main",
    "liepc-step-response": "sim_node.step_response:main",
}

REQUIRED_EXEC_DEPENDS = {
    "rclpy",
    "std_msgs",
    "geometry_msgs",
    "nav_msgs",
    "diagnostic_msgs",
    "rosgraph_msgs",
    "builtin_interfaces",
    "python3-numpy",
    "python3-yaml",
    "python3-matplotlib",
    "python3-tqdm",
}

# Third-party (non-ROS) imports of the package code and their rosdep keys.
ROSDEP_KEYS = {
    "numpy": "python3-numpy",
    "yaml": "python3-yaml",
    "matplotlib": "python3-matplotlib",
    "tqdm": "python3-tqdm",
    "pymap3d": "python3-pymap3d",
    # a ROS package without a PyPI wheel: imported where present (sim_node's /tf)
    "tf2_msgs": "tf2_msgs",
}
# Imports with no apt package: package.xml must at least name them (in a pip-key comment).
PIP_ONLY = {"rosbags", "mcap", "mcap_ros2", "pymavlink", "jsbsim", "pymap3d"}

IGNORED_WHEN_COPYING = shutil.ignore_patterns(
    ".git", ".venv", "runs", "build", "install", "log", "*.egg-info", "__pycache__",
    ".pytest_cache", ".ruff_cache", ".hypothesis",
)


# --- helpers -------------------------------------------------------------------------------


def _setup_py_tree() -> ast.Module:
    return ast.parse((ROOT / "setup.py").read_text(encoding="utf-8"))


def _setup_call_keywords() -> dict[str, ast.expr]:
    for node in ast.walk(_setup_py_tree()):
        if isinstance(node, ast.Call) and getattr(node.func, "id", None) == "setup":
            return {kw.arg: kw.value for kw in node.keywords if kw.arg}
    raise AssertionError("setup.py has no setup(...) call")


def _console_scripts() -> dict[str, str]:
    entry_points = ast.literal_eval(_setup_call_keywords()["entry_points"])
    scripts = {}
    for spec in entry_points["console_scripts"]:
        name, target = (part.strip() for part in spec.split("=", 1))
        scripts[name] = target
    return scripts


def _package_xml() -> ET.Element:
    return ET.parse(ROOT / "package.xml").getroot()


def _fenced_block_after(text: str, marker: str) -> list[str]:
    """Lines of the first fenced code block after ``marker`` (non-empty, stripped)."""
    start = text.index(marker) + len(marker)
    match = re.search(r"^```[^\n]*\n(.*?)^```", text[start:], re.MULTILINE | re.DOTALL)
    assert match, f"no fenced code block after {marker} in README.md"
    return [line.strip() for line in match.group(1).splitlines() if line.strip()]


def _git_mode(path: str) -> str | None:
    """The mode git records for ``path``, or None outside a git checkout."""
    if not (ROOT / ".git").exists() or shutil.which("git") is None:
        return None
    out = subprocess.run(
        ["git", "ls-files", "-s", "--", path], cwd=ROOT, capture_output=True, text=True
    )
    if out.returncode != 0 or not out.stdout.strip():
        return None
    return out.stdout.split()[0]


def _imported_top_level_modules() -> set[str]:
    names: set[str] = set()
    for package in PYTHON_PACKAGES:
        for source in sorted((ROOT / package).rglob("*.py")):
            tree = ast.parse(source.read_text(encoding="utf-8"), filename=str(source))
            for node in ast.walk(tree):
                if isinstance(node, ast.Import):
                    names.update(alias.name.split(".")[0] for alias in node.names)
                elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                    names.add(node.module.split(".")[0])
    return names


def _ament_prefixes() -> list[Path]:
    prefixes = [Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    return [*prefixes, Path(sys.prefix)]


def _is_ros_package(name: str) -> bool:
    return any(
        (prefix / "share/ament_index/resource_index/packages" / name).exists()
        for prefix in _ament_prefixes()
    )


# --- (1) the colcon-style install layout ------------------------------------------------------


@pytest.fixture(scope="module")
def installed_prefix(tmp_path_factory) -> Path:
    """Run colcon's ``setup.py install`` on a copy of the checkout; return the prefix."""
    base = tmp_path_factory.mktemp("install")
    source = base / "src"
    prefix = base / "prefix"
    shutil.copytree(ROOT, source, ignore=IGNORED_WHEN_COPYING, symlinks=True)
    cmd = [
        sys.executable,
        "setup.py",
        "install",
        "--prefix",
        str(prefix),
        "--single-version-externally-managed",
        "--record",
        str(prefix / "rec.txt"),
    ]
    result = subprocess.run(cmd, cwd=source, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, f"{' '.join(cmd)} failed:\n{result.stdout}\n{result.stderr}"
    return prefix


def test_console_scripts_installed_in_lib_package(installed_prefix):
    for name in CONSOLE_SCRIPTS:
        script = installed_prefix / "lib" / PACKAGE / name
        assert script.is_file(), f"{script} missing (setup.cfg install_scripts?)"
        assert os.access(script, os.X_OK), f"{script} is not executable"


def test_ament_index_marker_and_package_xml_installed(installed_prefix):
    marker = installed_prefix / "share/ament_index/resource_index/packages" / PACKAGE
    assert marker.is_file()
    installed_xml = installed_prefix / "share" / PACKAGE / "package.xml"
    assert installed_xml.read_bytes() == (ROOT / "package.xml").read_bytes()


def test_every_config_file_installed(installed_prefix):
    config = ROOT / "config"
    files = [p for p in config.rglob("*") if p.is_file()] if config.is_dir() else []
    missing = [
        str(p.relative_to(ROOT))
        for p in files
        if "__pycache__" not in p.parts
        and not (installed_prefix / "share" / PACKAGE / p.relative_to(ROOT)).is_file()
    ]
    assert not missing, (
        f"not installed under share/{PACKAGE}: {missing}; setup.py data_files installs only "
        "config/*.yaml and config/missions/*.yaml - add a data_files entry for new folders"
    )


def test_launch_files_installed(installed_prefix):
    launch = ROOT / "launch"
    for path in sorted(launch.glob("*.launch.py")):
        assert (installed_prefix / "share" / PACKAGE / "launch" / path.name).is_file(), path


def test_python_packages_installed(installed_prefix):
    site_packages = list(installed_prefix.glob("lib/python*/site-packages"))
    assert len(site_packages) == 1, site_packages
    for package in PYTHON_PACKAGES:
        if not (ROOT / package).is_dir():
            continue  # not written yet
        assert (ROOT / package / "__init__.py").is_file(), f"{package}/__init__.py missing"
        for module in (ROOT / package).rglob("*.py"):
            if "__pycache__" in module.parts:
                continue
            installed = site_packages[0] / module.relative_to(ROOT)
            assert installed.is_file(), f"{module.relative_to(ROOT)} not installed"
    assert not (site_packages[0] / "test").exists(), "the test folder must not be installed"


# --- (2) package.xml ------------------------------------------------------------------------


def test_package_xml_header():
    root = _package_xml()
    assert root.tag == "package"
    assert root.get("format") == "3"
    assert root.findtext("name") == PACKAGE
    assert root.findtext("license") == "Apache-2.0"
    assert root.findtext("export/build_type") == "ament_python"
    version = ast.literal_eval(_setup_call_keywords()["version"])
    assert root.findtext("version") == version == "0.1.0"


def test_package_xml_dependencies():
    root = _package_xml()
    exec_depends = {e.text.strip() for e in root.findall("exec_depend")}
    test_depends = {e.text.strip() for e in root.findall("test_depend")}
    assert exec_depends >= REQUIRED_EXEC_DEPENDS, REQUIRED_EXEC_DEPENDS - exec_depends
    assert {"python3-pytest", "python3-hypothesis"} <= test_depends
    assert test_depends & {"ament_flake8", "ament_ruff", "python3-ruff"}


def test_imports_of_the_code_are_declared():
    """Every ROS package and third-party module the code imports is in package.xml."""
    root = _package_xml()
    exec_depends = {e.text.strip() for e in root.findall("exec_depend")}
    xml_text = (ROOT / "package.xml").read_text(encoding="utf-8")
    problems = []
    for name in sorted(_imported_top_level_modules()):
        if name in sys.stdlib_module_names or name in PYTHON_PACKAGES or name == "__future__":
            continue
        if name in ROSDEP_KEYS:
            if ROSDEP_KEYS[name] not in exec_depends:
                problems.append(f"{name}: add <exec_depend>{ROSDEP_KEYS[name]}</exec_depend>")
        elif name in PIP_ONLY:
            if name.split("_")[0] not in xml_text:
                problems.append(f"{name}: mention the pip-only dependency in package.xml")
        elif _is_ros_package(name):
            if name not in exec_depends:
                problems.append(f"{name}: add <exec_depend>{name}</exec_depend>")
        else:
            problems.append(
                f"{name}: unknown dependency; add its rosdep key to package.xml and to "
                "ROSDEP_KEYS (or PIP_ONLY) in test/test_packaging.py"
            )
    assert not problems, "\n".join(problems)


# --- (3) the README's commands and CI ------------------------------------------------------


def test_ci_runs_exactly_the_readme_test_command():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    command = _fenced_block_after(readme, "<!-- test-command -->")
    assert command == ["./scripts/test"], command
    ci_lines = [
        line.strip()
        for line in (ROOT / ".ci/run").read_text(encoding="utf-8").splitlines()
        if line.strip() and not line.strip().startswith("#")
    ]
    assert ci_lines[-1] == f"exec {command[0]}", ci_lines
    assert "set -euo pipefail" in ci_lines


def test_readme_main_command():
    readme = (ROOT / "README.md").read_text(encoding="utf-8")
    assert _fenced_block_after(readme, "<!-- main-command -->") == ["./scripts/fly"]


@pytest.mark.parametrize("path", [".ci/run", "scripts/test", "scripts/fly"])
def test_entry_scripts_are_executable(path):
    script = ROOT / path
    assert os.access(script, os.X_OK), f"{path} is not executable"
    assert script.read_text(encoding="utf-8").startswith("#!/usr/bin/env bash\n")
    mode = _git_mode(path)
    assert mode in (None, "100755"), f"git records {path} as {mode}: git update-index --chmod=+x"


# --- (4) setup.py, setup.cfg, pyproject.toml, requirements.txt ------------------------------


def test_console_scripts_declared():
    assert _console_scripts() == CONSOLE_SCRIPTS


def test_install_requires_has_no_ros_wheels():
    requires = ast.literal_eval(_setup_call_keywords()["install_requires"])
    assert not [r for r in requires if re.match(r"(?i)ros[-_]|rclpy\b", r)], requires


def test_setup_cfg_puts_scripts_where_ros2_run_looks():
    text = (ROOT / "setup.cfg").read_text(encoding="utf-8")
    assert "script_dir=$base/lib/liepc_guidance" in text.replace(" ", "")
    assert "install_scripts=$base/lib/liepc_guidance" in text.replace(" ", "")


def test_pyproject_is_tool_configuration_only():
    config = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))
    assert "build-system" not in config and "project" not in config
    pytest_config = config["tool"]["pytest"]["ini_options"]
    assert pytest_config["testpaths"] == ["test"]
    markers = {m.split(":")[0] for m in pytest_config["markers"]}
    assert {"slow", "ros"} <= markers


def test_requirements_are_pinned():
    names = set()
    for raw in (ROOT / "requirements.txt").read_text(encoding="utf-8").splitlines():
        line = raw.split("#", 1)[0].strip()
        if not line:
            continue
        assert re.fullmatch(r"[A-Za-z0-9][A-Za-z0-9._-]*==[A-Za-z0-9.+!-]+", line), raw
        names.add(re.sub(r"[-_.]+", "-", line.split("==")[0]).lower())
    for top in (
        "ros-jazzy-rclpy", "ros-jazzy-common-interfaces", "ros-jazzy-rmw-fastrtps-cpp",
        "numpy", "pyyaml", "rosbags", "matplotlib", "pytest", "hypothesis", "mcap",
        "mcap-ros2-support", "ruff", "tqdm", "pymavlink", "pymap3d",
    ):
        assert top in names, f"{top} not pinned in requirements.txt"


# --- the ROS environment --------------------------------------------------------------------


def _load_ros_environment():
    path = ROOT / PACKAGE / "ros" / "environment.py"
    spec = importlib.util.spec_from_file_location("_liepc_ros_environment", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_ensure_localhost_discovery_sets_default(monkeypatch):
    # With LIEPC_DDS_TRANSPORT=shm the range stays rmw's LOCALHOST (shared memory + UDP).
    monkeypatch.setenv("LIEPC_DDS_TRANSPORT", "shm")
    monkeypatch.delenv("ROS_AUTOMATIC_DISCOVERY_RANGE", raising=False)
    _load_ros_environment().ensure_localhost_discovery()
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "")
    _load_ros_environment().ensure_localhost_discovery()
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "LOCALHOST"


def test_localhost_discovery_uses_the_loopback_udp_profile_by_default(monkeypatch):
    for name in ("LIEPC_DDS_TRANSPORT", "FASTRTPS_DEFAULT_PROFILES_FILE",
                 "FASTDDS_DEFAULT_PROFILES_FILE", "RMW_IMPLEMENTATION",
                 "ROS_AUTOMATIC_DISCOVERY_RANGE"):
        monkeypatch.delenv(name, raising=False)
    _load_ros_environment().ensure_localhost_discovery()
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"
    profile = Path(os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"])
    # The checkout's config/ or an installed share/ (share.config_dir): the same file.
    text = profile.read_text()
    assert text == (ROOT / "config" / "dds" / "fastdds_udp_loopback.xml").read_text()
    assert "<address>127.0.0.1</address>" in text and "SHM" not in text.split("-->")[-1]
    assert "Multicast" not in text.split("-->")[-1]     # no multicast locator at all
    # A second entry point in a child process keeps what the first chose.
    _load_ros_environment().ensure_localhost_discovery()
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SYSTEM_DEFAULT"


@pytest.mark.parametrize("env", [
    {"LIEPC_DDS_TRANSPORT": "shm"},
    {"FASTRTPS_DEFAULT_PROFILES_FILE": "/somewhere/mine.xml"},
    {"FASTDDS_DEFAULT_PROFILES_FILE": "/somewhere/mine.xml"},
    {"RMW_IMPLEMENTATION": "rmw_cyclonedds_cpp"},
    {"ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"},
])
def test_the_udp_profile_leaves_other_choices_alone(env):
    environ = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", **env}
    before = dict(environ)
    assert not _load_ros_environment().use_loopback_udp_transport(environ)
    assert environ == before


def test_no_system_default_range_without_the_profile(tmp_path):
    environ = {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    env = _load_ros_environment()
    assert not env.use_loopback_udp_transport(environ, profile=tmp_path / "missing.xml")
    assert environ == {"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    with pytest.raises(ValueError, match="LIEPC_DDS_TRANSPORT='tcp'"):
        env.use_loopback_udp_transport({**environ, "LIEPC_DDS_TRANSPORT": "tcp"})


def test_ensure_localhost_discovery_keeps_user_choice(monkeypatch):
    monkeypatch.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "SUBNET")
    _load_ros_environment().ensure_localhost_discovery()
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] == "SUBNET"


def test_test_session_uses_its_own_domain():
    domain = int(os.environ["ROS_DOMAIN_ID"])
    assert 1 <= domain <= 101
    assert os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"]
    child = subprocess.run(
        [sys.executable, "-c", "import os; print(os.environ['ROS_DOMAIN_ID'])"],
        capture_output=True, text=True, check=True,
    )
    assert child.stdout.strip() == str(domain)


def test_share_directory_is_the_live_checkout():
    """Under scripts/setup_env.sh the package's share folder points into the checkout."""
    if not os.environ.get("LIEPC_AMENT_OVERLAY"):
        pytest.skip("not run through ./scripts/test (no ament overlay in the environment)")
    from ament_index_python.packages import get_package_share_directory

    share = Path(get_package_share_directory(PACKAGE))
    assert (share / "package.xml").resolve() == (ROOT / "package.xml").resolve()
    assert (share / "config").resolve() == (ROOT / "config").resolve()
