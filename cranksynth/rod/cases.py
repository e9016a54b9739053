"""Table 6.1 of the dissertation: the 27 parameter cases of chapter 6."""

from __future__ import annotations

from cranksynth.errors import check_int
from cranksynth.rod.params import Design

#: case -> (xi, S, mu2, mu3, mu4), as printed in Table 6.1.
TABLE_6_1: dict[int, tuple[float, float, float, float, float]] = {
    1: (0.005, 0.0, 0.02, 0.0, 0.0),
    2: (0.005, 0.5, 0.02, 0.0, 0.0),
    3: (0.005, 1.0, 0.02, 0.0, 0.0),
    4: (0.01, 0.0, 0.02, 0.0, 0.0),
    5: (0.01, 0.5, 0.02, 0.0, 0.0),
    6: (0.01, 1.0, 0.02, 0.0, 0.0),
    7: (0.05, 0.0, 0.02, 0.0, 0.0),
    8: (0.05, 0.5, 0.02, 0.0, 0.0),
    9: (0.05, 1.0, 0.02, 0.0, 0.0),
    10: (0.1, 0.0, 0.02, 0.0, 0.0),
    11: (0.1, 0.5, 0.02, 0.0, 0.0),
    12: (0.1, 1.0, 0.02, 0.0, 0.0),
    13: (0.01, 0.0, 0.04, 0.0, 0.0),
    14: (0.01, 0.5, 0.04, 0.0, 0.0),
    15: (0.01, 1.0, 0.04, 0.0, 0.0),
    16: (0.05, 0.0, 0.04, 0.0, 0.0),
    17: (0.05, 0.5, 0.04, 0.0, 0.0),
    18: (0.05, 1.0, 0.04, 0.0, 0.0),
    19: (0.01, 0.0, 0.02, 0.0, 0.4),
    20: (0.01, 0.5, 0.02, 0.0, 0.4),
    21: (0.01, 1.0, 0.02, 0.0, 0.4),
    22: (0.05, 0.0, 0.02, 0.0, 0.4),
    23: (0.05, 0.5, 0.02, 0.0, 0.4),
    24: (0.05, 1.0, 0.02, 0.0, 0.4),
    25: (0.01, 0.0, 0.02, 0.08, 0.0),
    26: (0.01, 0.5, 0.02, 0.08, 0.0),
    27: (0.01, 1.0, 0.02, 0.08, 0.0),
}


def case(n: int, variant: str = "printed") -> Design:
    """The Design of Table 6.1 case ``n``.

    Parameters
    ----------
    n : int
        The case, an integer 1..27 (an integral float such as 5.0 too; not
        2.5, not the string "5", not a bool: those are mistakes, not cases).
    variant : str, default "printed"
        The form of the rod equation (as for :class:`~cranksynth.Design`).
        The cases name the dissertation's computations, so they default to its
        equation (4.21) as printed, not to the Design's default, the exact rod:
        ``case(5, variant="exact")`` is case 5 on the exact rod (with the
        Design's default mode count).

    Raises
    ------
    ParameterError
        ``n`` is not an integer 1..27.
    """
    n = check_int("case", n, 1, max(TABLE_6_1))
    xi, S, mu2, mu3, mu4 = TABLE_6_1[n]
    return Design(S=S, xi=xi, mu2=mu2, mu3=mu3, mu4=mu4, variant=variant)
