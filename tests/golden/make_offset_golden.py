"""Write tests/golden/distributed_orbit_offset0.npz: the distributed rod's periodic orbit
(states at the mesh points, ``orb.x``) of tests/test_slider.py's design and speed.

The file in the repository was written with the code of commit 45a91cf, before the
piston-pin offset existed; the test asserts that an orbit at offset 0 reproduces it
bit for bit.  Run from the repository root:  python tests/golden/make_offset_golden.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

import cranksynth as cs

DESIGN = dict(S=0.5, xi=0.03, mu2=0.02, eta=0.01, alpha2=3.06)
OMEGA = 0.7


def main() -> None:
    orb = cs.periodic_orbit(cs.Design(**DESIGN), omega=OMEGA)
    np.savez_compressed(Path(__file__).parent / "distributed_orbit_offset0.npz", x=orb.x)


if __name__ == "__main__":
    main()
