"""The speed range of a study centred on its operating speed: :mod:`cranksynth.rod.ranges`.

The rule lives in the lowest layers (the tolerance study below ``study`` uses it too);
``cranksynth.study.ranges`` names the same objects.
"""

from cranksynth.rod.ranges import (
    HARMONICS_TOP,
    NEIGHBOURHOOD,
    RESONANCE_FACTOR,
    RESONANCES,
    Resonance,
    StudyRange,
    harmonics_range,
    resonance,
    study_range,
    superharmonic,
)

__all__ = ["HARMONICS_TOP", "NEIGHBOURHOOD", "RESONANCES", "RESONANCE_FACTOR", "Resonance", "StudyRange",
           "harmonics_range", "resonance", "study_range", "superharmonic"]
