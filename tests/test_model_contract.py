"""The model contract is one documented list: every optional member that a module of the
package looks up on a model (``getattr(model, "name", ...)`` or ``hasattr``) is in the table
of docs/architecture.md, and every member in the table is looked up somewhere or declared on
:class:`cranksynth.core.model.Model`."""

import ast
import functools
import re
from pathlib import Path

import cranksynth.core.model as base

ROOT = Path(__file__).resolve().parents[1]
PACKAGE = ROOT / "cranksynth"


def _is_model(node: ast.AST) -> bool:
    """An expression naming a model: ``model``, ``self.model``, ``design.model``, ``m`` ..."""
    text = ast.unparse(node)
    return text == "model" or text.endswith(".model")


@functools.cache
def looked_up() -> dict[str, set[str]]:
    found: dict[str, set[str]] = {}
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text(), filename=str(path))
        for node in ast.walk(tree):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Name)
                    and node.func.id in ("getattr", "hasattr") and len(node.args) >= 2
                    and _is_model(node.args[0]) and isinstance(node.args[1], ast.Constant)
                    and isinstance(node.args[1].value, str)):
                found.setdefault(node.args[1].value, set()).add(path.relative_to(ROOT).as_posix())
    return found


def documented() -> set[str]:
    lines = (ROOT / "docs" / "architecture.md").read_text().splitlines()
    start = next(i for i, line in enumerate(lines) if line.strip().startswith("| member | default"))
    names = set()
    for line in lines[start + 2:]:
        if not line.strip().startswith("|"):
            break
        names.add(re.match(r"\|\s*`([a-z_]+)", line.strip()).group(1))
    return names


def test_every_member_looked_up_on_a_model_is_in_the_contract_table():
    found = looked_up()
    assert len(found) >= 10          # the scan finds the lookups (it would pass vacuously if not)
    missing = {name: sorted(where) for name, where in found.items() if name not in documented()}
    assert not missing, f"model members read but not in docs/architecture.md's contract table: {missing}"


def test_every_member_in_the_table_is_used_or_declared():
    found = looked_up()
    declared = {k for k in vars(base.Model) if not k.startswith("_")} | set(base.Model.__annotations__)
    stale = documented() - set(found) - declared
    assert not stale, f"docs/architecture.md lists model members nothing reads: {sorted(stale)}"
