"""Run the fuzz suite and print its counts (examples tried and behaved, per area).

Usage (from the repository root)::

    python tests/fuzz_counts.py            # the derandomized suite, as CI runs it
    python tests/fuzz_counts.py --random --scale 4   # new examples, four times as many

Prints one line per area (``tried behaved``), the total, the known gaps of the
numerical core's options classes (strict xfails) and the outcome mix, and
exits with pytest's status.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", action="store_true", help="new random examples (not derandomized)")
    ap.add_argument("--scale", type=float, default=1.0, help="multiply every max_examples by this")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "counts.json"
        env = {**os.environ, "CRANKSYNTH_FUZZ_COUNTS": str(path), "CRANKSYNTH_FUZZ_SCALE": str(args.scale),
               "PYTHONPATH": os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")])}
        if args.random:
            env["CRANKSYNTH_FUZZ_RANDOM"] = "1"
        rc = subprocess.run([sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider",
                             str(ROOT / "tests" / "test_fuzz.py")], cwd=ROOT, env=env,
                            stdout=subprocess.DEVNULL, check=False).returncode
        if not path.exists():
            print("the fuzz suite did not run (see pytest's output)", file=sys.stderr)
            return rc or 1
        counts = json.loads(path.read_text())
    print(f"{'area':<32} {'tried':>7} {'behaved':>8}")
    for area, c in sorted(counts["areas"].items()):
        print(f"{area:<32} {c['tried']:7d} {c['behaved']:8d}")
    t = counts["total"]
    print(f"{'total':<32} {t['tried']:7d} {t['behaved']:8d}")
    for area, n in sorted(counts.get("known_core_gaps", {}).items()):
        print(f"{area:<32} {n:7d} cases xfail(strict): the core's pending validation")
    return rc


if __name__ == "__main__":
    sys.exit(main())
