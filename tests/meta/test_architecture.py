"""The package's import graph (docs/architecture.md): no cycle, no private name imported
across modules, and the stages import one way only.

Walks every module under src/loadersim with :mod:`ast`: module-level and
function-level imports alike (a lazy import is an edge too); only imports under
``if TYPE_CHECKING:`` are left out, since they never run.
"""

from __future__ import annotations

import ast
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"
PACKAGE = SRC / "loadersim"

#: The stages, lowest first: a module may import its own stage and the stages before
#: it, never a later one. ``loadersim.errors`` belongs to ``_core``; the package's
#: ``__init__`` (which imports nothing but ``errors`` and the public names, lazily by
#: name), ``cli``, ``bench`` and ``testing`` sit on top and may import anything;
#: ``loadersim.__main__`` (``python -m loadersim``) is part of ``cli``.
STAGES = ("_core", "output", "mechanism", "motion", "planning", "control", "studies", "live")
TOP = ("cli", "bench", "testing")
STAGE_OF_MODULE = {"loadersim.errors": "_core", "loadersim.__main__": "cli"}


def _modules() -> dict[str, Path]:
    mods = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        parts = list(p.relative_to(SRC).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts.pop()
        mods[".".join(parts)] = p
    return mods


def _type_checking_nodes(tree: ast.AST) -> set[int]:
    skip = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.If) and "TYPE_CHECKING" in ast.unparse(node.test):
            skip.update(id(n) for stmt in node.body for n in ast.walk(stmt))
    return skip


def _imports(name: str, path: Path, mods: dict[str, Path]):
    """(target module, imported name or None) for every import of a loadersim module."""
    tree = ast.parse(path.read_text("utf-8"))
    skip = _type_checking_nodes(tree)
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name.split(".")[0] == "loadersim":
                    yield a.name, None
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "loadersim":
                continue
            for a in node.names:
                full = f"{target}.{a.name}"
                yield (full, None) if full in mods else (target, a.name)


MODS = _modules()
EDGES = {
    name: sorted({t for t, _ in _imports(name, p, MODS) if t in MODS and t != name})
    for name, p in MODS.items()
}


def _stage(module: str) -> str | None:
    if module in STAGE_OF_MODULE:
        return STAGE_OF_MODULE[module]
    parts = module.split(".")
    return parts[1] if len(parts) > 1 and parts[1] in STAGES + TOP else None


def test_every_module_has_a_stage():
    homeless = [m for m in MODS if m != "loadersim" and _stage(m) is None]
    assert homeless == [], f"modules outside every stage: {homeless}"


def test_no_import_cycle():
    index, low, stack, on_stack, cycles = {}, {}, [], set(), []

    def visit(v):  # Tarjan's strongly connected components
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in EDGES[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                cycles.append(sorted(comp))

    for v in MODS:
        if v not in index:
            visit(v)
    assert cycles == [], f"import cycles: {cycles}"


@pytest.mark.slow
def test_no_private_name_imported_from_another_module():
    private = [
        f"{name} imports {target}.{imported}"
        for name, p in MODS.items()
        for target, imported in _imports(name, p, MODS)
        if imported is not None and imported.startswith("_") and target != name
    ]
    assert private == [], "private names imported across modules:\n" + "\n".join(private)


def test_stages_import_one_way():
    order = {s: i for i, s in enumerate(STAGES)}
    wrong = []
    for name, targets in EDGES.items():
        here = _stage(name)
        if here not in order:  # the package root, cli, bench, testing
            continue
        for t in targets:
            there = _stage(t)
            if there in TOP or (there in order and order[there] > order[here]):
                wrong.append(f"{name} ({here}) imports {t} ({there})")
    assert wrong == [], "imports against the stage order:\n" + "\n".join(wrong)


@pytest.mark.parametrize("module", ["loadersim", "loadersim.cli"])
def test_entry_points_import_no_stage_at_module_level(module):
    """``import loadersim`` and the console script stay cheap (start-up, issue 11)."""
    path = MODS[module]
    tree = ast.parse(path.read_text("utf-8"))
    package = module
    heavy = []
    for node in tree.body:
        if isinstance(node, ast.ImportFrom) and node.level:
            target = ".".join([package] + ([node.module] if node.module else []))
            if _stage(target) not in (None, "_core"):
                heavy.append(target)
    assert heavy == []
