"""launch/liepc.launch.py: what can be checked without ROS 2 launch (not a wheel here).

It parses as Python, names executables that setup.py installs and parameter files that
exist, declares its arguments, and setup.py installs it to share/liepc_guidance/launch
(test_packaging's colcon-style install checks the file lands there). Where ``launch_ros``
is importable (a colcon workspace), generate_launch_description() is also built.
"""

import ast
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
LAUNCH = ROOT / "launch" / "liepc.launch.py"


def _calls(tree: ast.Module, name: str) -> list[ast.Call]:
    return [n for n in ast.walk(tree) if isinstance(n, ast.Call)
            and getattr(n.func, "id", getattr(n.func, "attr", None)) == name]


def _kw(call: ast.Call, key: str):
    return next((k.value for k in call.keywords if k.arg == key), None)


@pytest.fixture(scope="module")
def tree() -> ast.Module:
    return ast.parse(LAUNCH.read_text(encoding="utf-8"), filename=str(LAUNCH))


def test_defines_generate_launch_description(tree):
    names = [n.name for n in tree.body if isinstance(n, ast.FunctionDef)]
    assert "generate_launch_description" in names


def test_nodes_name_installed_executables(tree):
    from test_packaging import _console_scripts

    scripts = _console_scripts()
    nodes = _calls(tree, "Node")
    executables = {ast.literal_eval(_kw(n, "executable")) for n in nodes}
    assert executables == {"sim_node", "guidance_node", "mavlink_bridge"}
    assert executables <= set(scripts)
    for node in nodes:
        assert _kw(node, "package") is not None


def test_parameter_files_exist_in_config(tree):
    joined = [c for c in _calls(tree, "PathJoinSubstitution")]
    files = {elt.value for c in joined for elt in c.args[0].elts
             if isinstance(elt, ast.Constant) and str(elt.value).endswith(".yaml")}
    assert files == {"guidance.yaml", "sim.yaml", "mavlink_bridge.yaml"}
    for name in files:
        assert (ROOT / "config" / name).is_file(), name


def test_arguments_and_the_mavros_remap(tree):
    declared = {ast.literal_eval(c.args[0]) for c in _calls(tree, "DeclareLaunchArgument")}
    assert {"plant", "namespace", "odom_qos", "guidance_params", "sim_params",
            "bridge_params", "connection", "use_sim_time"} <= declared
    text = LAUNCH.read_text(encoding="utf-8")
    assert '("odom", "/mavros/local_position/odom")' in text


def test_setup_installs_the_launch_folder():
    setup = (ROOT / "setup.py").read_text(encoding="utf-8")
    assert '"/launch", sorted(glob("launch/*.launch.py"))' in setup


def test_builds_where_ros2_launch_is_installed():
    if importlib.util.find_spec("launch_ros") is None:
        pytest.skip("ROS 2 launch (launch, launch_ros) is not installable from PyPI here")
    spec = importlib.util.spec_from_file_location("liepc_launch", LAUNCH)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert module.generate_launch_description().entities
