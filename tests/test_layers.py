"""The package's imports only go down the layers of docs/architecture.md.

Every import statement of every module (also those inside functions) is
parsed with ``ast`` and resolved to a module of the package; the test fails
on an import from a higher layer, on a cycle between modules, on a module
that imports the top-level package (``import cranksynth``, ``from .. import
name`` of a name defined in ``cranksynth/__init__.py``), and on a private
name (leading underscore) imported from another module.
"""

import ast
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "cranksynth"

#: Layer of each module (the first matching prefix wins); see docs/architecture.md.
LAYERS = [
    (0, ("errors", "special", "files", "_version", "_gauss", "_compile", "_util")),
    (1, ("models", "model", "params", "cases", "ranges")),
    (2, ("floquet", "simulate", "collocation")),
    (3, ("sensitivity", "continuation", "stress")),
    (4, ("mms", "certificates", "modal")),
    (5, ("design", "sweep")),
    (6, ("study",)),
    (7, ("plotting", "report")),
    (8, ("cli", "__main__")),
]


def layer_of(mod: str) -> int:
    top = mod.split(".")[0]
    for level, names in LAYERS:
        if top in names:
            return level
    raise AssertionError(f"module cranksynth.{mod} has no layer in tests/test_layers.py "
                         "(and docs/architecture.md)")


def modules() -> dict[str, Path]:
    out = {}
    for f in PKG.rglob("*.py"):
        rel = f.relative_to(PKG).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        if parts:
            out[".".join(parts)] = f
    return out


MODULES = modules()


def _resolve(mod: str, is_pkg: bool, node: ast.ImportFrom) -> str:
    """The absolute module (relative to the package, "" = the package) of a from-import."""
    if node.level == 0:
        name = node.module or ""
        assert name == "cranksynth" or name.startswith("cranksynth."), name
        return name[len("cranksynth"):].lstrip(".")
    base = mod.split(".") if mod else []
    if not is_pkg:
        base = base[:-1]
    base = base[:len(base) - (node.level - 1)] if node.level > 1 else base
    return ".".join(base + ([node.module] if node.module else []))


def imports(mod: str) -> list[tuple[str, str | None, int]]:
    """(imported module, imported name or None, line) of a module's package imports."""
    path = MODULES[mod]
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            for a in node.names:
                if a.name == "cranksynth" or a.name.startswith("cranksynth."):
                    out.append((a.name[len("cranksynth"):].lstrip("."), None, node.lineno))
        elif isinstance(node, ast.ImportFrom):
            if node.level == 0 and not (node.module or "").startswith("cranksynth"):
                continue
            target = _resolve(mod, is_pkg, node)
            for a in node.names:
                sub = f"{target}.{a.name}" if target else a.name
                if sub in MODULES:
                    out.append((sub, None, node.lineno))
                else:
                    out.append((target, a.name, node.lineno))
    return out


def test_every_module_has_a_layer():
    for mod in MODULES:
        layer_of(mod)


@pytest.mark.parametrize("mod", sorted(m for m in MODULES))
def test_imports_go_down(mod):
    mine = layer_of(mod)
    for target, name, line in imports(mod):
        if target == "":
            pytest.fail(f"cranksynth.{mod}:{line} imports the top-level package (name {name!r})")
        assert target in MODULES, f"cranksynth.{mod}:{line} imports unknown cranksynth.{target}"
        if target.split(".")[0] == mod.split(".")[0]:
            continue        # within one package of a layer; cycles are checked below
        assert layer_of(target) <= mine, (f"cranksynth.{mod}:{line} (layer {mine}) imports "
                                          f"cranksynth.{target} (layer {layer_of(target)}): an upward import")


@pytest.mark.parametrize("mod", sorted(m for m in MODULES))
def test_no_private_names_across_modules(mod):
    for target, name, line in imports(mod):
        dunder = name is not None and name.startswith("__") and name.endswith("__")
        if name is not None and name.startswith("_") and not dunder and target != mod:
            pytest.fail(f"cranksynth.{mod}:{line} imports the private name {name} from cranksynth.{target}")


def test_no_import_cycles():
    graph = {m: {t for t, _, _ in imports(m) if t and t != m and not m.startswith(t + ".")} for m in MODULES}
    # a package's __init__ re-exports its modules: edges from a package to its own modules are not cycles
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for t in sorted(graph.get(m, ())):
            if state.get(t) == 1:
                cycle = stack[stack.index(t):] + [t]
                pytest.fail("import cycle: " + " -> ".join(f"cranksynth.{c}" for c in cycle))
            if state.get(t) is None:
                visit(t)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if state.get(m) is None:
            visit(m)
