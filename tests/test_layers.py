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

#: Layer of each module: the longest entry that is the module or a package holding it;
#: see docs/architecture.md.  core/ is generic numerics, rod/ the connecting rod's physics
#: (above core), analysis/ the analyses of rod designs (above rod).
LAYERS = [
    (0, ("errors", "files", "_version", "_util", "core._gauss", "core._compile", "core.special")),
    (1, ("core.model",)),
    (2, ("core.floquet", "core.lmi", "core.simulate", "core.collocation")),
    (3, ("core.sensitivity", "core.continuation")),
    (4, ("rod.slider", "rod.single_mode", "rod.galerkin", "rod.exact", "rod.distributed",
         "rod.distributed_blocks", "rod.reduced_model", "rod.distributed_model", "rod.params", "rod.units",
         "rod.cases", "rod.ranges", "models")),
    (5, ("rod.stress", "rod.modal", "rod.mms")),
    (6, ("analysis.certificates",)),
    (7, ("analysis.design", "analysis.sweep")),
    (8, ("study",)),
    (9, ("plotting", "report")),
    (10, ("cli", "__main__")),
]

#: The layer packages: their __init__ only documents (imports nothing).
LAYER_PACKAGES = ("core", "rod", "analysis")

#: What each layer package must not import (also inside functions).
ABOVE = {
    "core": ("rod", "analysis", "study", "report", "plotting", "cli", "__main__", "models"),
    "rod": ("analysis", "study", "report", "plotting", "cli", "__main__"),
}


def entry_of(mod: str) -> tuple[int, str]:
    """(layer, entry of LAYERS) of a module."""
    if mod in LAYER_PACKAGES:
        return 0, mod
    best = None
    for level, names in LAYERS:
        for name in names:
            if (mod == name or mod.startswith(name + ".")) and (best is None or len(name) > len(best[1])):
                best = (level, name)
    if best is None:
        raise AssertionError(f"module cranksynth.{mod} has no layer in tests/test_layers.py "
                             "(and docs/architecture.md)")
    return best


def layer_of(mod: str) -> int:
    return entry_of(mod)[0]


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
        if entry_of(target)[1] == entry_of(mod)[1]:
            continue        # within one module or package of a layer; cycles are checked below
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


def test_collocation_modules_import_in_the_order_of_its_docstring():
    """core/collocation/ is one module per job; its __init__ lists them in an order, and each
    imports only modules listed before it (never the package itself: that would be a cycle)."""
    import re

    doc = ast.get_docstring(ast.parse(MODULES["core.collocation"].read_text(encoding="utf-8")))
    order = re.findall(r"^\* :mod:`\.(\w+)`", doc, flags=re.M)
    assert sorted(order) == sorted(m.rsplit(".", 1)[1] for m in MODULES if m.startswith("core.collocation."))
    for i, name in enumerate(order):
        for target, _, line in imports(f"core.collocation.{name}"):
            if target == "core.collocation" or target.startswith("core.collocation."):
                assert target.rsplit(".", 1)[1] in order[:i], (
                    f"cranksynth.core.collocation.{name}:{line} imports cranksynth.{target}, "
                    f"not one of the modules before it ({', '.join(order[:i]) or 'none'})")


def test_layer_packages_only_document():
    for pkg in LAYER_PACKAGES:
        assert pkg in MODULES, f"cranksynth/{pkg}/__init__.py is missing"
        assert imports(pkg) == [], f"cranksynth/{pkg}/__init__.py imports modules of the package"


@pytest.mark.parametrize("pkg", sorted(ABOVE))
def test_layer_package_imports_nothing_above(pkg):
    """core/ imports nothing of the rod or anything above it; rod/ nothing of analysis/ and above."""
    mods = [m for m in MODULES if m == pkg or m.startswith(pkg + ".")]
    assert len(mods) > 1, pkg
    for mod in mods:
        for target, _, line in imports(mod):
            top = target.split(".")[0]
            assert top not in ABOVE[pkg], f"cranksynth.{mod}:{line} imports cranksynth.{target}"
