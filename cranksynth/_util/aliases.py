"""The package's old module paths, kept as deprecated aliases of the modules' new places.

The modules moved into ``cranksynth.core`` (generic numerics), ``cranksynth.rod`` (the
connecting rod's physics) and ``cranksynth.analysis`` (optimization, sweeps, certificates);
CHANGELOG.md lists the moves.  An import by an old path (``import cranksynth.collocation``,
``from cranksynth.mms import primary``, ``cs.collocation``, a pickle or a sweep log that
names an old module) warns with a :class:`DeprecationWarning` naming the new path and
gives the new module itself: one module object under both names, so classes,
``isinstance`` checks and pickles agree.  ``import cranksynth`` never warns.

The aliases are a finder on ``sys.meta_path`` rather than modules at the old paths, so
no file of the package stands where a module used to be.
"""

from __future__ import annotations

import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import os
import sys
import types
import warnings
from typing import Any

#: Old module -> new module; a package maps every module under it (CHANGELOG.md).
MOVED: dict[str, str] = {
    "cranksynth.models.base": "cranksynth.core.model",
    "cranksynth.special": "cranksynth.core.special",
    "cranksynth._gauss": "cranksynth.core._gauss",
    "cranksynth._compile": "cranksynth.core._compile",
    "cranksynth.floquet": "cranksynth.core.floquet",
    "cranksynth.simulate": "cranksynth.core.simulate",
    "cranksynth.collocation": "cranksynth.core.collocation",
    "cranksynth.sensitivity": "cranksynth.core.sensitivity",
    "cranksynth.continuation": "cranksynth.core.continuation",
    "cranksynth.params": "cranksynth.rod.params",
    "cranksynth.cases": "cranksynth.rod.cases",
    "cranksynth.ranges": "cranksynth.rod.ranges",
    "cranksynth.stress": "cranksynth.rod.stress",
    "cranksynth.modal": "cranksynth.rod.modal",
    "cranksynth.mms": "cranksynth.rod.mms",
    "cranksynth.models.slider": "cranksynth.rod.slider",
    "cranksynth.model": "cranksynth.rod.single_mode",
    "cranksynth.models.galerkin": "cranksynth.rod.galerkin",
    "cranksynth.models.exact": "cranksynth.rod.exact",
    "cranksynth.models.rod": "cranksynth.rod.reduced_model",
    "cranksynth.models.distributed": "cranksynth.rod.distributed",
    "cranksynth.models.continuum": "cranksynth.rod.distributed_model",
    "cranksynth.models.stageblocks": "cranksynth.rod.distributed_blocks",
    "cranksynth.design": "cranksynth.analysis.design",
    "cranksynth.sweep": "cranksynth.analysis.sweep",
    "cranksynth.certificates": "cranksynth.analysis.certificates",
}


def new_name(name: str) -> str | None:
    """The new dotted name of an old module path, or None if ``name`` is not an old path."""
    for old, new in MOVED.items():
        if name == old or name.startswith(old + "."):
            return new + name[len(old):]
    return None


def _stacklevel() -> int:
    """The ``stacklevel`` that points a warning raised in this module at the import statement:
    past this module, ``importlib.import_module`` and the packages' ``__getattr__`` (the
    import system's own frames, ``<frozen importlib._bootstrap>``, are not counted: the
    warnings module skips them itself)."""
    package = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    internal = {__file__, importlib.__file__, os.path.join(package, "__init__.py"),
                os.path.join(package, "models", "__init__.py")}
    frame, level = sys._getframe(1), 1
    while frame is not None:
        name = frame.f_code.co_filename
        bootstrap = "importlib" in name and "_bootstrap" in name
        if not bootstrap and name not in internal:
            break
        frame = frame.f_back
        level += 0 if bootstrap else 1
    return level


class AliasFinder(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Imports an old module path as the module at its new path, with a DeprecationWarning."""

    def __init__(self) -> None:
        self._specs: dict[str, Any] = {}

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> Any:
        if new_name(fullname) is None:
            return None
        return importlib.machinery.ModuleSpec(fullname, self)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        new = new_name(spec.name)
        assert new is not None
        warnings.warn(f"{spec.name} is deprecated; import {new}", DeprecationWarning,
                      stacklevel=_stacklevel())
        module = importlib.import_module(new)
        # the import system then binds the module as an attribute of the parent it reached by
        # the old path (the new package): a function there of the same name (design.optimize)
        # must stay
        parent = sys.modules.get(spec.name.rpartition(".")[0])
        if parent is not None and type(parent) is types.ModuleType:
            parent.__class__ = Package
        # the import system sets the alias's spec on the module it is given: put the
        # module's own back in exec_module
        self._specs[spec.name] = module.__spec__
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        alias = module.__spec__.name if module.__spec__ is not None else None
        if alias in self._specs:
            module.__spec__ = self._specs.pop(alias)


class Package(types.ModuleType):
    """The module type of ``cranksynth``, ``cranksynth.models`` and of a package reached by an
    old path.

    The import system binds an imported submodule as an attribute of its parent; the
    alias ``cranksynth.simulate`` (a module) must not replace the function
    ``cranksynth.simulate``, nor ``cranksynth.models.rod`` the function ``rod``, nor
    ``cranksynth.design.optimize`` the function ``optimize``.
    """

    def __setattr__(self, name: str, value: Any) -> None:
        current = self.__dict__.get(name)
        if isinstance(value, types.ModuleType) and current is not None \
                and not isinstance(current, types.ModuleType):
            return
        super().__setattr__(name, value)


def attribute(package: str, name: str) -> types.ModuleType:
    """``package.name`` for a module that used to be a submodule of ``package`` (the
    module ``__getattr__`` of ``cranksynth`` and ``cranksynth.models``), with the warning."""
    if new_name(f"{package}.{name}") is None:
        raise AttributeError(f"module {package!r} has no attribute {name!r}")
    return importlib.import_module(f"{package}.{name}")


def deprecated_name(module: str, name: str, new: str, value: Any) -> Any:
    """``value``, the object a renamed public name of ``module`` now is, with a
    :class:`DeprecationWarning` naming the new name ``new`` (a module ``__getattr__``
    calls it: CHANGELOG.md lists the renamed names)."""
    warnings.warn(f"{module}.{name} is deprecated; use {new}", DeprecationWarning, stacklevel=3)
    return value


def adopt(package: str) -> None:
    """Give the (imported) package ``package`` the module type :class:`Package`."""
    sys.modules[package].__class__ = Package


def install() -> None:
    """Put the finder first on ``sys.meta_path`` (once): before the path finder, so a
    submodule of an old package path (``cranksynth.mms.primary``) is never loaded a
    second time from the new package's directory."""
    if not any(isinstance(f, AliasFinder) for f in sys.meta_path):
        sys.meta_path.insert(0, AliasFinder())


# installed as the package imports this module (cranksynth/__init__.py, before anything else
# of the package), so an old path works from the first import on
install()
