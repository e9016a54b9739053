"""``python -m cranksynth``: the ``cranksynth`` command (:func:`cranksynth.cli.main`)."""

import sys

from cranksynth.cli import main

sys.exit(main())
