"""The package graph: the generator never imports the trainer, ``blade`` imports only downwards
through its capability levels, modules import no cycle (lazy imports inside functions included),
and loading a config or a CLI's help stays light."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
PACKAGES = ("bedlamcc", "blade")


def module_name(path: Path) -> str:
    parts = path.relative_to(ROOT).with_suffix("").parts
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def imported_modules(path: Path, known: set[str]) -> set[str]:
    """Project modules ``path`` imports anywhere (functions included), TYPE_CHECKING aside."""
    tree = ast.parse(path.read_text())
    skipped = {id(node) for block in ast.walk(tree) if isinstance(block, ast.If)
               and "TYPE_CHECKING" in ast.unparse(block.test) for node in ast.walk(block)}
    found = set()
    for node in ast.walk(tree):
        if id(node) in skipped:
            continue
        names = []
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module] + [f"{node.module}.{alias.name}" for alias in node.names]
        found.update(name for name in names if name in known)
    return found


def import_graph() -> dict[str, set[str]]:
    files = [p for package in PACKAGES for p in (ROOT / package).rglob("*.py")]
    known = {module_name(p) for p in files}
    graph = {module_name(p): imported_modules(p, known) for p in files}
    for name, targets in graph.items():  # importing a.b imports the package a first
        targets.discard(name)
    return graph


def test_the_generator_never_imports_the_trainer():
    offenders = {name: sorted(t for t in targets if t.split(".")[0] == "blade")
                 for name, targets in import_graph().items() if name.startswith("bedlamcc")}
    assert not {k: v for k, v in offenders.items() if v}


BLADE_LEVELS = {
    # top: the commands, then what they drive, down to the shared parts at the bottom
    "cli": 8,
    "export": 7, "demo": 7,
    "evaluation": 6,
    "wild": 5, "tasks": 5,
    "pose": 4, "camera": 4,
    "tz": 3, "keypoints": 3,
    "training": 2,
    "metrics": 1, "data": 1, "report": 1,
    "geometry": 0, "models": 0,
}
"""The capability (first name below ``blade``) of every module, by level: a module imports only
its own capability or a lower level; ``pose`` and ``camera`` share a level and never import each
other. ``blade/__init__`` imports nothing of its own (its names load lazily)."""


def capability(module: str) -> str | None:
    parts = module.split(".")
    return parts[1] if parts[0] == "blade" and len(parts) > 1 else None


def test_every_blade_module_has_a_level():
    assert {capability(name) for name in import_graph() if capability(name)} <= set(BLADE_LEVELS)


def test_blade_imports_only_downwards():
    upward = []
    for name, targets in import_graph().items():
        source = capability(name)
        if source is None:
            continue
        for target in targets:
            other = capability(target)
            if other is None or other == source:
                continue
            if BLADE_LEVELS[other] >= BLADE_LEVELS[source]:
                upward.append(f"{name} -> {target}")
    assert not upward, sorted(upward)


def test_the_level_test_catches_an_upward_import(tmp_path, monkeypatch):
    """A training module that imports F^Tz is reported (the check above is not vacuous)."""
    graph = import_graph()
    graph["blade.training.loop"] = graph["blade.training.loop"] | {"blade.tz.task"}
    monkeypatch.setattr(sys.modules[__name__], "import_graph", lambda: graph)
    with pytest.raises(AssertionError, match="blade.training.loop -> blade.tz.task"):
        test_blade_imports_only_downwards()


def test_no_import_cycles():
    graph = import_graph()
    # a package's __init__ re-exporting its submodules is not a cycle of their making
    edges = {name: {t for t in targets if not name.startswith(t + ".")} for name, targets in graph.items()}
    state: dict[str, int] = {}
    cycles = []

    def visit(node, path):
        state[node] = 1
        for nxt in sorted(edges.get(node, ())):
            if state.get(nxt) == 1:
                cycles.append(path[path.index(nxt):] + [nxt] if nxt in path else [node, nxt])
            elif nxt not in state:
                visit(nxt, path + [nxt])
        state[node] = 2

    for node in sorted(edges):
        if node not in state:
            visit(node, [node])
    assert not cycles, cycles


@pytest.mark.parametrize("module, heavy", [
    ("bedlamcc.config.dataset", ("torch", "scipy", "bpy")),
    ("bedlamcc.skeleton", ("torch", "scipy", "pydantic")),
    ("blade.cli", ("torch", "transformers", "numpy")),
    ("bedlamcc.cli", ("torch", "scipy", "numpy", "pydantic")),
])
def test_light_modules_stay_light(module, heavy):
    code = f"import sys, {module}; print(sorted(m for m in {heavy!r} if m in sys.modules))"
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"
