"""Architecture rules: the import graph has no cycles, counting the imports inside
functions too (a function-local import only hides a cycle); one gravity, named world frames."""

from __future__ import annotations

import ast
from pathlib import Path

import mavcore

PACKAGE = Path(mavcore.__file__).parent


def module_name(path: Path) -> str:
    parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def import_graph() -> dict[str, set[str]]:
    """Module -> the mavcore modules it imports (anywhere in its body)."""
    modules = {module_name(p): p for p in PACKAGE.rglob("*.py")}
    graph: dict[str, set[str]] = {name: set() for name in modules}
    for name, path in modules.items():
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            targets: list[str] = []
            if isinstance(node, ast.Import):
                targets = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                base = node.module or ""
                if node.level:  # relative import
                    anchor = package.rsplit(".", node.level - 1)[0] if node.level > 1 else package
                    base = f"{anchor}.{base}" if base else anchor
                # `from pkg import sub` imports the submodule when there is one.
                targets = [
                    f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base
                    for a in node.names
                ]
            graph[name].update(t for t in targets if t in modules and t != name)
    return graph


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    state: dict[str, int] = {}  # 1 on the stack, 2 done
    stack: list[str] = []

    def visit(node: str) -> list[str] | None:
        state[node] = 1
        stack.append(node)
        for nxt in sorted(graph[node]):
            if state.get(nxt) == 1:
                return stack[stack.index(nxt) :] + [nxt]
            if nxt not in state and (cycle := visit(nxt)):
                return cycle
        stack.pop()
        state[node] = 2
        return None

    for node in sorted(graph):
        if node not in state and (cycle := visit(node)):
            return cycle
    return None


def test_graph_sees_function_local_imports() -> None:
    graph = import_graph()
    # mavcore.cli.main registers every area's CLI from inside a function.
    assert "mavcore.slam.cli" in graph["mavcore.cli.main"]


def test_import_graph_has_no_cycle() -> None:
    cycle = find_cycle(import_graph())
    assert cycle is None, "import cycle: " + " -> ".join(cycle or [])


def test_a_cycle_is_found() -> None:
    assert find_cycle({"a": {"b"}, "b": {"c"}, "c": {"a"}}) == ["a", "b", "c", "a"]
    assert find_cycle({"a": {"b"}, "b": set()}) is None


def test_one_gravity_and_named_world_frames() -> None:
    import numpy as np
    from mavcore.flow import vehicle
    from mavcore.flow.camera_loop import T_SYNTH_NED
    from mavcore.flow.euroc_check import G_WORLD
    from mavcore.fusion.moments import GRAVITY
    from mavcore.geometry import GRAVITY_M_S2, NED, T_ZUP_NED, WORLD_FRAMES, Z_UP
    from mavcore.servo.dynamics import PlanarQuadrotor
    from mavcore.synth.imu import ImuModel

    assert GRAVITY_M_S2 == 9.81
    assert vehicle.GRAVITY == PlanarQuadrotor().gravity == ImuModel().gravity == GRAVITY_M_S2
    np.testing.assert_array_equal(G_WORLD, [0.0, 0.0, -9.81])
    np.testing.assert_array_equal(GRAVITY, [0.0, 0.0, 9.81])
    # The NED corridor world maps onto the z-up world with gravity onto gravity.
    np.testing.assert_array_equal(T_ZUP_NED[:3, :3] @ NED.gravity, Z_UP.gravity)
    assert T_SYNTH_NED is T_ZUP_NED
    assert set(WORLD_FRAMES) == {"z_up", "ned", "first_camera"}
