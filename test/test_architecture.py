"""The layer rules of docs/ARCHITECTURE.md, checked over the AST of every module.

- ``liepc_guidance.core`` is ROS-free: it imports the standard library, numpy, yaml and
  pymap3d (geodetic missions),
  and nothing of ours outside the core (no ros/, bags/, tools/, sim_node).
- ``liepc_guidance.bags`` reads and writes bags without rclpy and without the nodes.
- ``liepc_guidance.ros`` never imports the developer tools.
- ``sim_node`` uses the core's public modules and the ROS glue (runtime, parameters,
  conversions, QoS), never a node module of the guidance package, nor the tools.
- No import cycle between our modules (function-level imports included: a lazy import
  hides a cycle, it does not remove it).
"""

from __future__ import annotations

import ast
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("liepc_guidance", "sim_node")
# pymap3d: pure-Python WGS-84 conversions of geodetic missions (core/geodetic.py), ROS-free.
CORE_THIRD_PARTY = {"numpy", "yaml", "pymap3d"}
NODE_MODULES = {"liepc_guidance.ros.guidance_node", "liepc_guidance.ros.recorder",
                "liepc_guidance.ros.mission_cli", "liepc_guidance.ros.bringup",
                "liepc_guidance.ros.mavlink_bridge"}


def _module_name(path: Path) -> str:
    parts = list(path.relative_to(ROOT).with_suffix("").parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _resolve(module: str, node: ast.ImportFrom) -> str:
    if node.level == 0:
        return node.module or ""
    base = module.split(".")[: -node.level]
    return ".".join(base + ([node.module] if node.module else []))


def _imports(path: Path) -> set[str]:
    """Every module ``path`` imports (``from a import b`` counts as a and a.b)."""
    module = _module_name(path)
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            target = _resolve(module, node)
            out.add(target)
            out.update(f"{target}.{alias.name}" for alias in node.names)
    return out


def _modules() -> dict[str, set[str]]:
    return {_module_name(p): _imports(p)
            for package in PACKAGES for p in sorted((ROOT / package).rglob("*.py"))}


MODULES = _modules()


def _ours(imports: set[str]) -> set[str]:
    """The imports that name one of our modules (a.b.c where a.b.c or a.b is a module)."""
    return {name for name in imports if name in MODULES}


def _in(name: str, *prefixes: str) -> bool:
    return any(name == p or name.startswith(p + ".") for p in prefixes)


def test_the_rules_see_every_layer():
    # Guard against a rule that checks nothing because a folder moved.
    for layer in ("core", "ros", "bags", "tools"):
        assert any(_in(m, f"liepc_guidance.{layer}") for m in MODULES), layer
    assert "liepc_guidance.core.guidance" in MODULES and "sim_node.sim_node" in MODULES
    assert any(_in(n, "rclpy") for n in MODULES["liepc_guidance.ros.guidance_node"])


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _in(m, "liepc_guidance.core")))
def test_core_is_ros_free_and_imports_nothing_above_it(module):
    imports = MODULES[module]
    third_party = {name.split(".")[0] for name in imports
                   if name and name.split(".")[0] not in sys.stdlib_module_names
                   and name.split(".")[0] not in PACKAGES and name != "__future__"}
    assert third_party <= CORE_THIRD_PARTY, f"{module} imports {third_party - CORE_THIRD_PARTY}"
    above = {n for n in _ours(imports) if not _in(n, "liepc_guidance.core")}
    assert not above, f"{module} imports {sorted(above)} from above the core"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _in(m, "liepc_guidance.bags")))
def test_bags_need_no_rclpy_and_no_nodes(module):
    imports = MODULES[module]
    assert not {n for n in imports if _in(n, "rclpy")}, module
    bad = {n for n in _ours(imports)
           if _in(n, "liepc_guidance.ros", "liepc_guidance.tools", "sim_node")}
    assert not bad, f"{module} imports {sorted(bad)}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _in(m, "liepc_guidance.ros")))
def test_ros_layer_does_not_import_tools(module):
    bad = {n for n in _ours(MODULES[module]) if _in(n, "liepc_guidance.tools")}
    assert not bad, f"{module} imports {sorted(bad)}"


@pytest.mark.parametrize("module", sorted(m for m in MODULES if _in(m, "sim_node")))
def test_sim_node_uses_no_guidance_node_module_and_no_tools(module):
    bad = {n for n in _ours(MODULES[module])
           if any(_in(n, node) for node in NODE_MODULES) or _in(n, "liepc_guidance.tools")}
    assert not bad, f"{module} imports {sorted(bad)}"


def test_the_process_launcher_is_stdlib_only():
    # Used by ros/bringup, tools/ and the tests, so it may import none of them (nor rclpy).
    imports = {n.split(".")[0] for n in MODULES["liepc_guidance.processes"] if n}
    assert imports <= set(sys.stdlib_module_names), imports


def _cycle() -> list[str] | None:
    graph = {m: sorted(_ours(imports) - {m}) for m, imports in MODULES.items()}
    # A package's __init__ is imported by its children implicitly; only explicit edges count.
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> list[str] | None:
        state[m] = 1
        stack.append(m)
        for n in graph[m]:
            if state.get(n) == 1:
                return stack[stack.index(n):] + [n]
            if n not in state and (found := visit(n)):
                return found
        stack.pop()
        state[m] = 2
        return None

    for m in graph:
        if m not in state and (found := visit(m)):
            return found
    return None


def test_no_import_cycle():
    assert _cycle() is None, " -> ".join(_cycle() or [])


def test_cycle_detector_finds_a_cycle(monkeypatch):
    fake = {"a.x": {"a.y"}, "a.y": {"a.z"}, "a.z": {"a.x"}}
    monkeypatch.setattr(sys.modules[__name__], "MODULES", fake)
    assert _cycle() == ["a.x", "a.y", "a.z", "a.x"]


def test_the_interface_table_is_ros_free():
    imports = MODULES["liepc_guidance.interfaces"]
    assert all(n.split(".")[0] in sys.stdlib_module_names or n == "__future__"
               for n in imports), imports


def _calls(path: Path, name: str) -> int:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return sum(1 for node in ast.walk(tree) if isinstance(node, ast.Call)
               and (getattr(node.func, "id", None) == name
                    or getattr(node.func, "attr", None) == name))


def test_qos_profiles_are_built_in_one_place():
    """Every QoS comes from the interface table through ros/qos.py (tests included)."""
    files = [p for package in (*PACKAGES, "test") for p in sorted((ROOT / package).rglob("*.py"))]
    builders = {str(p.relative_to(ROOT)) for p in files if _calls(p, "QoSProfile")}
    assert builders == {"liepc_guidance/ros/qos.py"}


MAX_MODULE_LINES = 620
"""Issue 11's "no product module over ~600 lines": a module that grows past it is split."""


@pytest.mark.parametrize("package", PACKAGES)
def test_no_product_module_is_too_long(package):
    long = {str(p.relative_to(ROOT)): n for p in sorted((ROOT / package).rglob("*.py"))
            if (n := len(p.read_text(encoding="utf-8").splitlines())) > MAX_MODULE_LINES}
    assert not long, long
