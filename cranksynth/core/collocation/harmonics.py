"""The harmonic quadrature of a periodic orbit on its collocation mesh.

:func:`harmonic_weights` gives the Fourier coefficients of a signal on the collocation
polynomial as weights on its mesh values and stages, cached per mesh: the one quadrature
of :meth:`PeriodicOrbit.harmonics`, the sweep's orbit task and the harmonic sensitivities.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from cranksynth.core._gauss import gauss_rule


@lru_cache(maxsize=64)
def _harmonic_quadrature(ncol: int, kmax: int, scheme: str, tau: bytes,
                         h: bytes) -> tuple[np.ndarray, np.ndarray]:
    tau_, h_ = np.frombuffer(tau), np.frombuffer(h)
    nq = ncol + 8 + int(math.ceil(2 * kmax / len(h_)))
    s, wq, W = gauss_rule(ncol, nq, scheme)
    t = tau_[:, None] + s[None, :] * h_[:, None]                                     # (N, q)
    E = np.exp(-2j * np.pi * np.arange(kmax + 1)[:, None, None] * t[None]) * (wq[None, None, :]
                                                                             * h_[None, :, None])
    A, B = E.sum(axis=2), h_[None, :, None] * (E @ W)                                # (k, N), (k, N, m)
    # shared by every caller of one mesh: read-only so that none can change another's
    A.setflags(write=False)
    B.setflags(write=False)
    return A, B


def harmonic_weights(mesh_tau: np.ndarray, mesh_h: np.ndarray, ncol: int, kmax: int,
                     scheme: str = "gauss") -> tuple[np.ndarray, np.ndarray]:
    """The harmonic quadrature of a periodic orbit as weights on its mesh values and stages.

    The Fourier coefficients ``c_n = int_0^1 y(tau) exp(-2 pi i n tau) dtau``
    (tau = t / P) of a signal y on the collocation polynomial of ``scheme``
    are ``c_n = A[n] @ y_j + sum_jl B[n, j, l] K_jl`` with ``y_j`` the signal
    at the mesh points and ``K_jl`` its stage derivatives (over tau).  The
    integral is a Gauss rule with ncol + 8 + 2 kmax / ntst points per
    interval: exact for the polynomial part and far below the discretization
    error for the exponential.  :meth:`PeriodicOrbit.harmonics`, the sweep's
    ``orbit`` task and the harmonic sensitivities all use these weights
    (cached per mesh, so a chunk of orbits on one mesh costs two small
    products each).

    Parameters
    ----------
    mesh_tau, mesh_h : (N,) ndarray
        Interval starts and lengths in tau in [0, 1].
    ncol : int
        Collocation points per interval.
    kmax : int
        Highest harmonic, >= 0.
    scheme : {"gauss", "radau"}
        The orbit's collocation scheme (:func:`collocation_scheme`: the options', else the model's).

    Returns
    -------
    A : (kmax + 1, N) complex ndarray, read-only
    B : (kmax + 1, N, ncol) complex ndarray, read-only
    """
    return _harmonic_quadrature(int(ncol), int(kmax), scheme, np.ascontiguousarray(mesh_tau, float).tobytes(),
                                np.ascontiguousarray(mesh_h, float).tobytes())
