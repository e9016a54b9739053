"""The old module paths (CHANGELOG.md, "module moves") are deprecated aliases of the new ones.

Every old path, each module of a moved package included, imports as the module at its new
path itself, with one DeprecationWarning that names the new path and points at the
importing line; ``import cranksynth`` warns of nothing; the package's functions whose names
were also modules (``cs.simulate``, ``cs.continuation``, ``cs.models.rod``) stay functions;
a pickle that names an old module loads.
"""

import importlib
import pickle
import pkgutil
import subprocess
import sys
import warnings

import pytest

import cranksynth as cs
from cranksynth._util import aliases


def old_paths() -> list[tuple[str, str]]:
    """(old path, new path) of every module that moved, the modules of moved packages included."""
    out = []
    for old, new in aliases.MOVED.items():
        out.append((old, new))
        module = importlib.import_module(new)
        for info in pkgutil.walk_packages(getattr(module, "__path__", []), prefix=new + "."):
            out.append((old + info.name[len(new):], info.name))
    return out


OLD_PATHS = old_paths()

#: Modules split out of a moved one, with no old path of their own: their names are reached
#: by the old path of the module they came from, which re-exports them (CHANGELOG.md), but
#: the helpers for the modules built on them and the names the split module added.
SPLIT = {"cranksynth.core.lmi": ("cranksynth.analysis.certificates", {"read_only", "sym_sqrt"}),
         # RodUnits (the former Scales) and omega_from_rpm came from rod.params; the units of a
         # dimensionless study are new
         "cranksynth.rod.units": ("cranksynth.rod.params", {"NO_UNITS", "NoUnits", "units_of"})}


@pytest.fixture(autouse=True)
def _no_trace():
    """Leave no old path behind: the import system binds an imported old path on its parent
    (``cs.collocation``), which would let a later test read it without the warning."""
    parents = [cs, cs.models] + [importlib.import_module(new) for _, new in OLD_PATHS
                                 if hasattr(importlib.import_module(new), "__path__")]
    before = {id(m): set(vars(m)) for m in parents}
    yield
    for m in parents:
        for name in set(vars(m)) - before[id(m)]:
            del vars(m)[name]
    for name in [n for n in sys.modules if aliases.new_name(n) is not None]:
        del sys.modules[name]


def import_old(old: str):
    """Import ``old`` afresh (as a first import by that path would), recording the warnings."""
    sys.modules.pop(old, None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        module = importlib.import_module(old)
    return module, caught


def test_the_table_covers_the_moves():
    # a package's modules come with it: 26 moves, every module of core/, rod/ and analysis/
    assert len(aliases.MOVED) == 26
    moved = {new for _, new in OLD_PATHS}
    for pkg in ("core", "rod", "analysis"):
        package = importlib.import_module(f"cranksynth.{pkg}")
        for info in pkgutil.walk_packages(package.__path__, prefix=package.__name__ + "."):
            assert info.name in moved or info.name in SPLIT, \
                f"{info.name} has no old path in cranksynth._util.aliases"


@pytest.mark.parametrize("split", sorted(SPLIT))
def test_a_split_module_s_names_are_reached_by_the_old_path(split):
    home, helpers = SPLIT[split]
    old = next(o for o, n in aliases.MOVED.items() if n == home)
    module, caught = import_old(old)
    assert [str(w.message) for w in caught] == [f"{old} is deprecated; import {home}"]
    new = importlib.import_module(split)
    names = set(new.__all__) - helpers
    assert names <= set(module.__all__), names - set(module.__all__)
    for name in names:
        assert getattr(module, name) is getattr(new, name)
        assert getattr(module, name).__module__ == split


@pytest.mark.parametrize(("old", "new"), OLD_PATHS)
def test_old_path_warns_and_is_the_new_module(old, new):
    parent, _, child = new.rpartition(".")
    before = getattr(importlib.import_module(parent), child, None)
    module, caught = import_old(old)
    if before is not None:     # a function of the package of the module's name stays (design.optimize)
        assert getattr(importlib.import_module(parent), child) is before
    assert module is importlib.import_module(new)
    assert module.__name__ == new and module.__spec__.name == new     # its own spec, not the alias's
    mine = [w for w in caught
            if issubclass(w.category, DeprecationWarning) and str(w.message).startswith(old + " ")]
    assert len(mine) == 1, [str(w.message) for w in caught]
    assert str(mine[0].message) == f"{old} is deprecated; import {new}"
    assert mine[0].filename == __file__          # the importing line, not the import system's
    public = getattr(module, "__all__", [n for n in vars(module) if not n.startswith("_")])
    for name in public:
        assert getattr(importlib.import_module(old), name) is getattr(importlib.import_module(new), name)


def test_a_module_of_an_old_package_is_loaded_once():
    from cranksynth.rod.mms import primary

    for name in ("cranksynth.mms", "cranksynth.mms.primary"):
        sys.modules.pop(name, None)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        old = importlib.import_module("cranksynth.mms.primary")
    assert old is primary and old.primary_resonance is primary.primary_resonance
    assert [str(w.message) for w in caught] == [
        "cranksynth.mms is deprecated; import cranksynth.rod.mms",
        "cranksynth.mms.primary is deprecated; import cranksynth.rod.mms.primary"]
    # one module object for the file, under its old and its new name
    loaded = {id(m) for m in list(sys.modules.values()) if getattr(m, "__file__", None) == primary.__file__}
    assert loaded == {id(primary)}


def test_import_cranksynth_warns_of_nothing():
    # cs.stress, cs.modal, cs.params and cs.cases are public modules of the package, as cs.mms
    code = ("import cranksynth, cranksynth.models, cranksynth.study, cranksynth.report, cranksynth.cli, "
            "cranksynth.plotting; cs = cranksynth; "
            "cs.stress.curvature, cs.modal.pair_points, cs.params.DEFAULT_MODES, cs.cases.TABLE_6_1; "
            "print(cranksynth.simulate.__name__, cranksynth.models.rod.__name__)")
    out = subprocess.run([sys.executable, "-W", "error::DeprecationWarning", "-c", code],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["simulate", "rod"]


@pytest.mark.parametrize(("package", "name"), [(cs, "simulate"), (cs, "continuation"), (cs.models, "rod")])
def test_an_old_path_does_not_replace_a_function(package, name):
    function = getattr(package, name)
    assert callable(function) and not isinstance(function, type(cs))
    module, _ = import_old(f"{package.__name__}.{name}")
    assert module is not function
    assert getattr(package, name) is function


@pytest.mark.parametrize(("package", "name", "new"), [(cs, "collocation", "cranksynth.core.collocation"),
                                                       (cs, "special", "cranksynth.core.special"),
                                                       (cs.models, "galerkin", "cranksynth.rod.galerkin")])
def test_old_submodule_attribute_warns(package, name, new):
    # (hasattr would read the attribute, with the warning)
    vars(package).pop(name, None)
    sys.modules.pop(f"{package.__name__}.{name}", None)
    with pytest.warns(DeprecationWarning, match=f"import {new}$"):
        module = getattr(package, name)
    assert module is importlib.import_module(new)


def test_unknown_attribute_is_an_attribute_error():
    assert not hasattr(cs, "no_such_module")
    assert not hasattr(cs.models, "no_such_module")
    with pytest.raises(AttributeError, match="no_such_module"):
        cs.models.no_such_module  # noqa: B018


def test_a_pickle_naming_an_old_module_loads():
    sys.modules.pop("cranksynth.collocation", None)
    with pytest.warns(DeprecationWarning, match="cranksynth.core.collocation"):
        cls = pickle.loads(b"ccranksynth.collocation\nCollocationOptions\n.")
    assert cls is cs.CollocationOptions
    options = pickle.loads(pickle.dumps(cs.CollocationOptions(ncol=5)))
    assert options == cs.CollocationOptions(ncol=5)
    assert type(options).__module__ == "cranksynth.core.collocation.options"
