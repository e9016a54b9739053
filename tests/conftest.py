"""Shared test configuration: the two tiers.

``python -m pytest -q`` (the README's command) runs the fast tier: every test not
marked ``@pytest.mark.slow``; the slow ones are deselected and counted in the summary.
``python -m pytest -q -m slow`` runs the slow validation tier alone (CI runs it after
the fast tier); any other ``-m`` expression is honoured as given.  The slow tests run
in a reduced form unless ``CRANKSYNTH_FULL=1`` is set, which also selects both tiers:
tests read ``full`` (the fixture below) to choose between a few representative cases
and the whole set.
"""

import os

import pytest

FULL = os.environ.get("CRANKSYNTH_FULL", "") == "1"


def pytest_collection_modifyitems(config, items) -> None:
    """Deselect the slow tier unless a marker expression or the full run asks for it."""
    if FULL or config.getoption("markexpr", ""):
        return
    slow = [item for item in items if item.get_closest_marker("slow") is not None]
    if slow:
        config.hook.pytest_deselected(items=slow)
        items[:] = [item for item in items if item.get_closest_marker("slow") is None]


@pytest.fixture(scope="session")
def full() -> bool:
    """True when the full (not reduced) validation is requested."""
    return FULL


from cranksynth.rod.cases import TABLE_6_1, case  # noqa: E402,F401  (re-exported for tests)


def pytest_terminal_summary(terminalreporter) -> None:
    """Print the fuzz suite's counts (examples tried and behaved, per area) when it ran;
    with CRANKSYNTH_FUZZ_COUNTS=PATH also write them there as JSON (tests/fuzz_counts.py)."""
    import json
    import sys

    mod = sys.modules.get("test_fuzz") or sys.modules.get("tests.test_fuzz")
    counts = dict(getattr(mod, "COUNTS", {}) or {})
    if not counts:
        return
    tw = terminalreporter
    tw.section("fuzz counts (examples tried / behaved)")
    gaps = {k: v for k, v in counts.items() if k.endswith("(known gaps)")}
    counts = {k: v for k, v in counts.items() if k not in gaps}
    for area, (tried, behaved) in sorted(counts.items()):
        tw.write_line(f"{area:<40} {tried:6d} {behaved:6d}")
    total = [sum(v[0] for v in counts.values()), sum(v[1] for v in counts.values())]
    tw.write_line(f"{'total':<40} {total[0]:6d} {total[1]:6d}")
    for area, (tried, _) in sorted(gaps.items()):
        tw.write_line(f"{area:<40} {tried:6d} cases, expected to fail (xfail strict)")
    for area, outcomes in sorted(dict(getattr(mod, "OUTCOMES", {}) or {}).items()):
        shown = ", ".join(f"{k}: {n}" for k, n in sorted(outcomes.items()))
        tw.write_line(f"{area + ' outcomes':<40} {shown}")
    path = os.environ.get("CRANKSYNTH_FUZZ_COUNTS")
    if path:
        with open(path, "w", encoding="utf-8") as fh:
            json.dump({"areas": {k: {"tried": v[0], "behaved": v[1]} for k, v in counts.items()},
                       "total": {"tried": total[0], "behaved": total[1]},
                       "known_core_gaps": {k: v[0] for k, v in gaps.items()}}, fh, indent=1)
