"""Shared test configuration.

Slow validation is marked ``@pytest.mark.slow``.  It always runs, but in a
reduced form unless ``CRANKSYNTH_FULL=1`` is set: tests read ``full`` (the
fixture below) to choose between a few representative cases and the whole set.
"""

import os

import pytest

FULL = os.environ.get("CRANKSYNTH_FULL", "") == "1"


@pytest.fixture(scope="session")
def full() -> bool:
    """True when the full (not reduced) validation is requested."""
    return FULL


from cranksynth.cases import TABLE_6_1, case  # noqa: E402,F401  (re-exported for tests)
