"""Natural frequencies of the distributed rod at rest."""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from cranksynth.errors import ParameterError
from cranksynth.rod.distributed.basis import Discretization, discretization, layout
from cranksynth.rod.distributed.lagrangian import rhs_jacobian_function
from cranksynth.rod.distributed.parameters import check_parameters, parameter_vector

__all__ = ["natural_frequencies"]


def natural_frequencies(p_values: Mapping[str, float], modes: int | Discretization, kind: str = "all", *,
                        degree: int | None = None, axial_degree: int | None = None) -> np.ndarray:
    """Natural frequencies of the rod at rest (xi = Omega = 0, no damping), in units of omega_1t.

    The linearization at rest decouples into the transverse (Timoshenko,
    pinned-pinned) and the axial (fixed bar with the end mass S) problems.

    Parameters
    ----------
    p_values : mapping
        Numeric parameters (:data:`PARAMETERS`); only S, eta, alpha2, alpha3
        matter (xi, Omega and the damping are set to zero here).
    modes : int or Discretization
        Number of frequencies returned per kind (and the discretization).
    kind : {"all", "transverse", "axial"}
        ``"transverse"``: the ``modes`` lowest frequencies of the transverse
        block (flexural ones, n^2 (1 - O(eta^2)); for very stubby rods the
        shear branch can enter); ``"axial"``: the ``modes`` lowest axial ones
        (beta_k / (pi^2 eta) with beta tan(beta) = 1/S); ``"all"``: both, merged.

    Returns
    -------
    ndarray, sorted ascending.

    Raises
    ------
    ParameterError
        Bad parameters or kind; a discretization that does not hold ``modes``
        frequencies of the requested kind.

    Examples
    --------
    >>> from cranksynth.rod.distributed import natural_frequencies
    >>> p = dict(S=0.5, xi=0, mu2=0, mu3=0, mu4=0, omega=0, eta=1e-3, alpha2=3.1, alpha3=1.0)
    >>> [round(float(w), 4) for w in natural_frequencies(p, 2, "transverse")]
    [1.0, 3.9997]
    """
    disc = discretization(modes, degree, axial_degree)
    if kind not in ("all", "transverse", "axial"):
        raise ParameterError("kind", kind, "'all', 'transverse' or 'axial'")
    pv = dict(check_parameters(p_values))
    pv.update(xi=0.0, omega=0.0, mu2=0.0, mu3=0.0, mu4=0.0)
    A = np.array(rhs_jacobian_function(disc)(0.0, np.zeros(disc.n_state), parameter_vector(pv))[1])
    sl = layout(disc)
    n = disc.n_dof
    out = []
    for k in ("transverse", "axial"):
        if kind not in (k, "all"):
            continue
        idx = np.r_[np.arange(n)[sl[k]], n + np.arange(n)[sl[k]]]
        lam = np.linalg.eigvals(A[np.ix_(idx, idx)])
        w = np.sort(np.abs(lam.imag[lam.imag > 0]))
        if k == "axial" and w.size < disc.modes or k == "transverse" and w.size < disc.modes:
            raise ParameterError("modes", disc.modes, f"<= {w.size} {k} frequencies for {disc}",
                                 "the discretization is too coarse for the requested modes")
        out.append(w[:disc.modes])
    return np.sort(np.concatenate(out))
