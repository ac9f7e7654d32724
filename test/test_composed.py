"""The composed process's command line (liepc_guidance.ros.composed), without DDS.

Its nodes over DDS (they fly, equal the offline simulator, keep their names and stop
cleanly) are tested in test_nodes.py.
"""

import pytest

pytest.importorskip("rclpy")
from liepc_guidance.ros import composed


def test_each_node_gets_the_arguments_after_its_name_and_the_rest_are_global():
    argv = ["--ros-args", "--log-level", "warn",
            "--node", "sim_node", "--ros-args", "-p", "lockstep:=true", "-r", "__ns:=/a",
            "--node", "guidance_node", "--ros-args", "--params-file", "g.yaml"]
    global_args, nodes = composed.split_arguments(argv)
    assert global_args == ["--ros-args", "--log-level", "warn"]
    assert nodes == [("sim_node", ["--ros-args", "-p", "lockstep:=true", "-r", "__ns:=/a"]),
                     ("guidance_node", ["--ros-args", "--params-file", "g.yaml"])]


@pytest.mark.parametrize(("argv", "says"), [
    ([], "no node"),
    (["--node"], "needs a node name"),
    (["--node", "recorder"], "'recorder': not one of sim_node, guidance_node"),
    (["--node", "sim_node", "--node", "sim_node"], "sim_node given twice"),
])
def test_a_bad_command_line_exits_2_naming_the_problem(argv, says, capsys):
    with pytest.raises(ValueError, match=says):
        composed.split_arguments(argv)
    assert composed.main(argv) == 2
    assert says in capsys.readouterr().err


def test_the_thread_layout_is_shared_unless_chosen(monkeypatch):
    monkeypatch.delenv(composed.THREADS_ENV, raising=False)
    assert composed.threads() is composed.Threads.SHARED
    monkeypatch.setenv(composed.THREADS_ENV, "separate")
    assert composed.threads() is composed.Threads.SEPARATE
    monkeypatch.setenv(composed.THREADS_ENV, "both")
    with pytest.raises(ValueError, match="LIEPC_COMPOSE_THREADS='both'"):
        composed.threads()
    assert composed.main(["--node", "sim_node"]) == 2
