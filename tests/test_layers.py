"""The package's layers: every import inside ``sb3_colregs`` points down (``docs/architecture.md``).

The test parses every module (no import is executed), collects each ``import`` / ``from ... import`` anywhere in
the file (function-level imports included: a lazy import that goes up still makes a cycle), and fails on any
edge from a layer to the same or a higher layer of another package. ``import sb3_colregs`` must stay light: it
may not pull in torch or Stable-Baselines3.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

PACKAGE = Path(__file__).resolve().parent.parent / "sb3_colregs"

#: Layer of each top-level module or subpackage of ``sb3_colregs``, bottom first. A module may import modules
#: of its own package and of strictly lower layers only.
LAYERS: dict[str, int] = {
    "_lazy": 0,
    "units": 0,
    "stats": 0,
    "pretrained": 0,
    # The package root registers the envs by entry-point string and re-exports TESAC lazily (so that
    # ``import sb3_colregs`` stays light); it imports nothing else, so every layer may import it.
    "__init__": 1,
    "colregs": 2,
    "world": 3,
    "scenarios": 4,
    "planning": 4,
    "navigation": 5,
    "envs": 6,
    "nn": 7,
    # The team tasks stand on the envs like the networks do; neither imports the other.
    "teams": 7,
    "tesac": 8,
    "control": 9,
    # Team training stands on TE-SAC and the team tasks, beside control; neither imports the other.
    "teams_training": 9,
    "evaluation": 10,
    "training": 11,
    # command-line modules
    "train": 12,
    "evaluate": 12,
    "tune": 12,
    "zoo": 12,
    "rollout": 12,
    "plot_training": 12,
    "train_team": 12,
    "evaluate_team": 12,
}


def _module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def _imports(path: Path, runtime_only: bool = False) -> list[tuple[int, str]]:
    """(line, absolute module) of every sb3_colregs import in the file, relative imports resolved."""
    return _imports_of(path.read_text(encoding="utf-8"), _module_name(path), path.name == "__init__.py", runtime_only)


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    """ids of the import nodes inside ``if TYPE_CHECKING:`` blocks (never executed: annotations only)."""
    inside: set[int] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            inside |= {id(n) for stmt in node.body for n in ast.walk(stmt)}
    return inside


def _imports_of(source: str, name: str, is_package: bool, runtime_only: bool = False) -> list[tuple[int, str]]:
    """Resolved sb3_colregs imports of a module's source; ``runtime_only`` drops the ``TYPE_CHECKING`` ones."""
    package = name if is_package else name.rsplit(".", 1)[0]
    out: list[tuple[int, str]] = []
    tree = ast.parse(source)
    skip = _type_checking_nodes(tree) if runtime_only else set()
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            out += [(node.lineno, a.name) for a in node.names if a.name.split(".")[0] == "sb3_colregs"]
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - (node.level - 1)]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "sb3_colregs":
                continue
            if target == "sb3_colregs":  # "from sb3_colregs import x": x is a submodule or a root name
                out += [(node.lineno, f"sb3_colregs.{a.name}") if (PACKAGE / a.name).exists()
                        or (PACKAGE / f"{a.name}.py").exists() else (node.lineno, "sb3_colregs")
                        for a in node.names]
            else:
                out.append((node.lineno, target))
    return out


def _unit(module: str) -> str:
    """The layer unit of a module: its top-level subpackage or module below ``sb3_colregs``."""
    parts = module.split(".")
    return parts[1] if len(parts) > 1 else "__init__"


def _modules() -> list[Path]:
    return sorted(PACKAGE.rglob("*.py"))


def test_every_unit_has_a_layer() -> None:
    units = {_unit(_module_name(p)) for p in _modules()}
    assert units - set(LAYERS) == set(), "new package or module without a layer: add it to LAYERS"
    assert set(LAYERS) - units == set(), "LAYERS names a package that does not exist"


def test_imports_point_down() -> None:
    bad = []
    for path in _modules():
        src = _unit(_module_name(path))
        for line, target in _imports(path):
            dst = _unit(target)
            if dst == src:
                continue
            if LAYERS[dst] >= LAYERS[src]:
                bad.append(f"{path.relative_to(PACKAGE.parent)}:{line} ({src}, layer {LAYERS[src]}) imports "
                           f"{target} ({dst}, layer {LAYERS[dst]})")
    assert not bad, "upward or sideways imports:\n" + "\n".join(bad)


def test_no_cycle_inside_a_package() -> None:
    """Within one package the run-time module graph is acyclic too (a package's ``__init__`` may import its
    modules; an import under ``if TYPE_CHECKING:`` is for annotations and never runs)."""
    graph: dict[str, set[str]] = {}
    for path in _modules():
        name = _module_name(path)
        if path.name == "__init__.py":
            continue
        graph[name] = {t for _, t in _imports(path, runtime_only=True)
                       if _unit(t) == _unit(name) and t != name and t in _all_names()}
    state: dict[str, int] = {}

    def visit(node: str, stack: list[str]) -> None:
        state[node] = 1
        for nxt in graph.get(node, ()):
            if state.get(nxt) == 1:
                pytest.fail("import cycle: " + " -> ".join([*stack[stack.index(nxt):], nxt]))
            if nxt not in state:
                visit(nxt, [*stack, nxt])
        state[node] = 2

    for node in graph:
        if node not in state:
            visit(node, [node])


def _all_names() -> set[str]:
    return {_module_name(p) for p in _modules()}


def test_layer_checker_sees_relative_and_function_level_imports() -> None:
    """The checker itself: a relative import and a lazy import inside a function are both found and resolved."""
    source = "from ..envs.nav import ColregsNavEnv\n\ndef f():\n    import sb3_colregs.tesac\n"
    found = _imports_of(source, "sb3_colregs.world.world", is_package=False)
    assert sorted(found) == [(1, "sb3_colregs.envs.nav"), (4, "sb3_colregs.tesac")]
    assert all(LAYERS[_unit(t)] > LAYERS["world"] for _, t in found)


def test_import_sb3_colregs_is_light() -> None:
    code = ("import sys, sb3_colregs, sb3_colregs.envs, sb3_colregs.world, sb3_colregs.scenarios, "
            "sb3_colregs.navigation; heavy = sorted(m for m in ('torch', 'stable_baselines3') if m in sys.modules); "
            "print(heavy)")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]", f"importing the package pulled in {out.stdout.strip()}"
