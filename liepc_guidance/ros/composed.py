"""Several of our nodes in one process, as a ROS 2 component container runs them (issue 17).

    python -m liepc_guidance.ros.composed [--ros-args GLOBAL...] \
        --node sim_node --ros-args --params-file config/sim.yaml -r __ns:=/uav1 ... \
        --node guidance_node --ros-args --params-file config/guidance.yaml -r __ns:=/uav1 ...

Each ``--node NAME`` starts the arguments of one node (its ``--ros-args``: parameter files,
``-p`` overrides, remaps, namespace); they are that node's alone (``use_global_arguments``
off, like a component's extra arguments), so each node has exactly the names, namespace,
parameters and topics it has in a process of its own, and its lean part (the plant's
``sim_node_io``, the guidance's ``guidance_node_control``) gets the same arguments
(:func:`~liepc_guidance.ros.runtime.part_options`). The guidance node keeps its parse
worker process. ``liepc-bringup --compose`` starts the plant and the guidance node this way.

Why: in lockstep the plant and the guidance take turns, so a step costs the CPU of both
processes, and each message between two processes costs rclpy, Fast DDS and the kernel
~120-160 us per process (``sendto``, the receive thread's wake-up, the executor thread's
wake-up: docs/BENCHMARKS.md). Fast DDS delivers between the entities of one process
intraprocess (its default, ``intraprocess_delivery`` FULL; the project's XML profile does
not change it): the writer's thread hands the sample to the reader, no UDP, no receive
thread. With ``LIEPC_COMPOSE_THREADS=shared`` (the default) every lean part runs on one
EventsExecutor thread, so an ``odom`` or ``cmd`` never changes threads either: the
publish queues the reader's event, and the same thread takes it once the callback
returns; the nodes proper (parameters, diagnostics, missions, timers) share one
SingleThreadedExecutor thread. ``separate``: one thread per rclpy node, as in separate
processes (measured slower: docs/BENCHMARKS.md "branch compose12").

SIGINT/SIGTERM stop every node (the nodes built last first); exit codes as
:func:`~liepc_guidance.ros.runtime.run_node`: 0 after a signal, 2 for invalid arguments or
parameters (a node that cannot be built: the ones before it are destroyed).
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from enum import Enum

from rclpy.node import Node

from liepc_guidance.ros.guidance_node import GuidanceNode
from liepc_guidance.ros.runtime import NodeFactory, run_nodes
from sim_node.sim_node import SimNode

NODE_FLAG = "--node"
"""Starts the arguments of one node."""
THREADS_ENV = "LIEPC_COMPOSE_THREADS"
"""Environment variable choosing the spin threads of a composed process (:class:`Threads`)."""


class Threads(Enum):
    """How the composed nodes' rclpy nodes are spread over spin threads."""

    SHARED = "shared"       # the lean parts on one thread, the nodes proper on another
    SEPARATE = "separate"   # one thread per rclpy node (as in separate processes)


COMPOSABLE: dict[str, Callable[..., Node]] = {"sim_node": SimNode,
                                              "guidance_node": GuidanceNode}
"""The nodes a composed process can run, by the name given after ``--node``; each class
lists its rclpy nodes with ``parts()``."""


def threads() -> Threads:
    """The thread layout from :data:`THREADS_ENV` (default shared); ValueError if unknown."""
    value = os.environ.get(THREADS_ENV, "").strip().lower() or Threads.SHARED.value
    try:
        return Threads(value)
    except ValueError:
        raise ValueError(f"{THREADS_ENV}={value!r}: expected one of "
                         f"{', '.join(t.value for t in Threads)}") from None


def split_arguments(argv: list[str]) -> tuple[list[str], list[tuple[str, list[str]]]]:
    """(the process's global arguments, [(node name, its arguments)]) of a command line.

    ValueError for no node, an unknown or repeated name, or ``--node`` without a name.
    """
    global_args: list[str] = []
    nodes: list[tuple[str, list[str]]] = []
    i = 0
    while i < len(argv):
        if argv[i] != NODE_FLAG:
            (nodes[-1][1] if nodes else global_args).append(argv[i])
            i += 1
            continue
        if i + 1 >= len(argv):
            raise ValueError(f"{NODE_FLAG} needs a node name ({', '.join(COMPOSABLE)})")
        name = argv[i + 1]
        if name not in COMPOSABLE:
            raise ValueError(f"{NODE_FLAG} {name!r}: not one of {', '.join(COMPOSABLE)}")
        if any(name == n for n, _ in nodes):
            raise ValueError(f"{NODE_FLAG} {name} given twice")
        nodes.append((name, []))
        i += 2
    if not nodes:
        raise ValueError(f"no node: give {NODE_FLAG} NAME [--ros-args ...] for each of "
                         f"{', '.join(COMPOSABLE)} to run")
    return global_args, nodes


def factories(nodes: list[tuple[str, list[str]]]) -> list[NodeFactory]:
    """A (factory, parts) pair per node: built with its own arguments only."""
    def build(cls: Callable[..., Node], cli_args: list[str]) -> Callable[[], Node]:
        return lambda: cls(cli_args=cli_args, use_global_arguments=False)

    return [(build(COMPOSABLE[name], args), COMPOSABLE[name].parts) for name, args in nodes]


def main(argv: list[str] | None = None) -> int:
    """Entry point (``python -m liepc_guidance.ros.composed``)."""
    argv = sys.argv[1:] if argv is None else argv
    try:
        global_args, nodes = split_arguments(argv)
        layout = threads()
    except ValueError as exc:
        print(f"composed: {exc}", file=sys.stderr)
        return 2
    return run_nodes(factories(nodes), "composed", [sys.argv[0], *global_args],
                     shared=layout is Threads.SHARED)


if __name__ == "__main__":
    sys.exit(main())
