"""The examples in the package's docstrings run and print what they show.

Every module of the package (but the ``__main__`` entry points, which run the command)
is imported and its docstring examples are run with :mod:`doctest`; an example whose
output differs from the printed one fails the test, so the docs' examples stay true.
The modules whose examples solve many orbits (a Pareto front, a response, a sweep) run
in the slow tier.
"""

import doctest
import importlib
import pkgutil
import warnings

import pytest

import cranksynth

#: Modules whose examples take over half a second of CPU (orbits, responses, sweeps,
#: fronts): the slow tier runs them.
SLOW = {
    "cranksynth.analysis.design.pareto",
    "cranksynth.study.dissertation",
    "cranksynth.rod.modal",
    "cranksynth.analysis.sweep",
    "cranksynth.analysis.sweep.steady",
    "cranksynth.rod.distributed.frequencies",
    "cranksynth.analysis.sweep.tolerance.study",
}


def _modules() -> list[str]:
    names = []
    for info in pkgutil.walk_packages(cranksynth.__path__, "cranksynth."):
        if info.name.endswith("__main__"):
            continue
        with warnings.catch_warnings():
            # the old module paths (cranksynth._util.aliases) are not modules of their own
            warnings.simplefilter("ignore", DeprecationWarning)
            mod = importlib.import_module(info.name)
        # a module whose examples are all marked +SKIP (a derivation's sympy run) has none to run
        skip = doctest.OPTIONFLAGS_BY_NAME["SKIP"]
        if any(not e.options.get(skip) for t in doctest.DocTestFinder().find(mod) for e in t.examples):
            names.append(info.name)
    return names


MODULES = _modules()


def test_the_package_has_examples():
    # the finder sees the examples at all (a broken walk would pass every test below)
    assert len(MODULES) >= 30
    assert "cranksynth.core.collocation.orbit" in MODULES


@pytest.mark.parametrize("name", [pytest.param(n, marks=pytest.mark.slow) if n in SLOW else n
                                  for n in MODULES])
def test_docstring_examples(name):
    mod = importlib.import_module(name)
    result = doctest.testmod(mod, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE,
                             report=False, verbose=False)
    assert result.attempted > 0
    assert result.failed == 0, f"{result.failed} of {result.attempted} examples of {name} differ (run " \
                               f"python -m doctest -v on the module to see which)"
