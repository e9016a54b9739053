"""``python -m cranksynth.cli``: the ``cranksynth`` command."""

import sys

from cranksynth.cli import main

sys.exit(main())
