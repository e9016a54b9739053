"""The result of a collocation solve: :class:`PeriodicOrbit`.

The orbit on its mesh (states, stages, monodromy, multipliers, dense samples, harmonics,
amplitudes, the rod's deflected shape), the start it was reached from
(:class:`OrbitStart`), :func:`build_orbit` (the PeriodicOrbit of a converged solution) and
:func:`output_weights` (the weights of a signal: the primary output, a state or a mode).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum
from functools import cached_property

import numpy as np

from cranksynth.core import floquet
from cranksynth.core._gauss import integrated_basis, integrated_lagrange, lagrange_values, tableau
from cranksynth.core.collocation.extremes import (
    orbit_amplitude,
    refined_amplitude,
    shape_weights_of,
    span_extreme,
)
from cranksynth.core.collocation.harmonics import harmonic_weights
from cranksynth.core.collocation.kernels import collocation_scheme
from cranksynth.core.collocation.options import CollocationOptions
from cranksynth.core.collocation.system import Linearization, System
from cranksynth.core.model import Model, contract
from cranksynth.errors import ParameterError, check_int


def output_weights(model: Model, component: int | None = None, mode: int | None = None) -> np.ndarray:
    """Weights w of the scalar signal ``w @ x``: the model's primary output,
    state ``component``, or modal coordinate ``mode`` (models with modes)."""
    if component is not None and mode is not None:
        raise ParameterError("component", component, "not given together with mode")
    if component is not None:
        i = check_int("component", component, 0, model.n - 1)
        w = np.zeros(model.n)
        w[i] = 1.0
        return w
    if mode is not None:
        fn = contract(model).mode_weights
        if fn is None:
            raise ParameterError("mode", mode, f"not available: model {contract(model).name!r} has no modes "
                                 "(use component=i)")
        return fn(mode)
    return model.output


class OrbitStart(StrEnum):
    """The start from which :func:`periodic_orbit` reached an orbit (``PeriodicOrbit.start``).

    ``GUESS``: the caller's orbit; the cold starts, tried in this order: ``MODEL`` (the
    model's own guess, the rod: the linear response, or rest), ``HOMOTOPY`` (the model's
    ``cold_homotopy`` values continued to the configured ones), ``RAMP`` (continuation in
    omega from speeds below and above), ``SIMULATION`` (the last period of a long
    simulation); ``NONE``: an orbit not made by :func:`periodic_orbit` (a branch's point).
    """

    GUESS = "guess"
    MODEL = "model"
    HOMOTOPY = "homotopy"
    RAMP = "ramp"
    SIMULATION = "simulation"
    NONE = "none"


@dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic steady state of a forced model on its collocation mesh.

    Attributes
    ----------
    design : Design or Configured
        The configured system (a rod :class:`~cranksynth.Design` or
        ``model.at(...)``).
    omega : float
        Forcing frequency (the rod's frequency ratio Omega).
    k : int
        Period multiple: the orbit has period ``k 2 pi / Omega`` (1 for the
        ordinary response, 2 on period-doubled branches).
    period : float
        ``k 2 pi / Omega`` in dimensionless time.
    mesh_x : (N+1, n) ndarray
        States at the mesh points tau_j (x_N = x_0); also :attr:`x`.
    stages : (N, ncol, n) ndarray
        Stage slopes dx/dtau at the Gauss points of each interval.
    t, v, vdot : ndarray
        Dense samples over one period of the primary output ``y`` (the rod:
        mid-span deflection v and its rate) for plotting.
    monodromy : (n, n) ndarray
        Monodromy matrix of the discretization (condensed collocation Jacobian).
    multipliers : (n,) complex ndarray
        Floquet multipliers, sorted by decreasing modulus.
    stable : bool
        All multipliers strictly inside the unit circle.
    amplitude : float
        max |y| over the period, computed on first access: located on the
        collocation polynomial, then refined by Gauss sub-steps from the
        (superconvergent) mesh state, so it is as accurate as the multipliers.
    amplitude_fast : float
        max |y| on the collocation polynomial itself (error O(h^(ncol+1));
        what branches store for plotting).
    norm : float
        RMS of y over the period, sqrt((1/P) int y^2 dt).
    iterations : int
        Newton iterations used.
    residuals : tuple of float
        Residual norm history.
    options : CollocationOptions
    start : OrbitStart
        The start the orbit was reached from.  A cold solve returns the first stable
        orbit of its starts, so an unstable orbit from a cold start means that no start
        reached a stable one (:func:`periodic_orbit`).
    """

    design: object
    omega: float
    k: int
    period: float
    mesh_tau: np.ndarray = field(repr=False)
    mesh_h: np.ndarray = field(repr=False)
    mesh_x: np.ndarray = field(repr=False)
    stages: np.ndarray = field(repr=False)
    monodromy: np.ndarray = field(repr=False)
    multipliers: np.ndarray
    stable: bool
    amplitude_fast: float
    norm: float
    iterations: int
    residuals: tuple = field(repr=False)
    options: CollocationOptions = field(repr=False)
    start: OrbitStart = OrbitStart.NONE

    @property
    def model(self) -> Model:
        return self.design.model

    @cached_property
    def _dense(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        ns = self.options.samples_per_interval
        s = np.arange(ns) / ns
        W = integrated_basis(self.ncol, tuple(s), self.scheme)           # (ns, m)
        X = self.mesh_x[:-1, None, :] + self.mesh_h[:, None, None] * np.einsum(
            "qm,jmn->jqn", W, self.stages)
        L = lagrange_values(self.nodes, s)                                # (ns, m)
        dX = np.einsum("qm,jmn->jqn", L, self.stages) / self.period      # dx/dt on the polynomial
        tau = (self.mesh_tau[:, None] + s[None, :] * self.mesh_h[:, None]).ravel()
        X = np.vstack([X.reshape(-1, self.n), self.mesh_x[-1]])
        dX = np.vstack([dX.reshape(-1, self.n), dX.reshape(-1, self.n)[:1]])
        return np.append(tau, 1.0) * self.period, X, dX

    @cached_property
    def amplitude(self) -> float:
        return refined_amplitude(self)

    @property
    def n(self) -> int:
        """State dimension."""
        return self.mesh_x.shape[1]

    @property
    def x(self) -> np.ndarray:
        """Mesh states (N+1, n), x_N = x_0."""
        return self.mesh_x

    @property
    def t(self) -> np.ndarray:
        """Dense sample times over one period (samples_per_interval per interval)."""
        return self._dense[0]

    @property
    def v(self) -> np.ndarray:
        """The primary output y = output @ x at :attr:`t` (the rod: mid-span deflection v)."""
        return self._dense[1] @ self.model.output

    @property
    def vdot(self) -> np.ndarray:
        """The rate of the primary output at :attr:`t` (the rod: the velocity state)."""
        rate = contract(self.model).output_rate
        if rate is not None:
            return self._dense[1] @ rate
        return self._dense[2] @ self.model.output

    @property
    def ntst(self) -> int:
        return len(self.mesh_h)

    @property
    def ncol(self) -> int:
        return self.stages.shape[1]

    @property
    def scheme(self) -> str:
        """The collocation points ("gauss" or "radau": the options', else the model's)."""
        return collocation_scheme(self.model, self.options)

    @property
    def nodes(self) -> np.ndarray:
        """The collocation nodes c (ncol,) in [0, 1] of each interval."""
        return tableau(self.ncol, self.scheme)[0]

    @property
    def x0(self) -> np.ndarray:
        """State at t = 0."""
        return self.mesh_x[0].copy()

    @property
    def spectral_radius(self) -> float:
        return float(np.abs(self.multipliers).max())

    def _eval_intervals(self, j: np.ndarray, s: np.ndarray) -> np.ndarray:
        W = integrated_lagrange(self.nodes, s)              # (q, m), arbitrary s
        Kj = self.stages[j]                                 # (q, m, n)
        return self.mesh_x[j] + self.mesh_h[j][:, None] * np.einsum("qm,qmn->qn", W, Kj)

    def locate(self, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interval index j and local coordinate s in [0, 1) of times t."""
        tau = np.mod(np.asarray(t, float) / self.period, 1.0)
        edges = np.append(self.mesh_tau, 1.0)
        j = np.clip(np.searchsorted(edges, tau, side="right") - 1, 0, self.ntst - 1)
        s = (tau - self.mesh_tau[j]) / self.mesh_h[j]
        return j, s

    def state(self, t: float | np.ndarray) -> np.ndarray:
        """State at times t (periodically extended); shape (..., n)."""
        t = np.asarray(t, float)
        j, s = self.locate(t.ravel())
        return self._eval_intervals(j, s).reshape(t.shape + (self.n,))

    __call__ = state

    def stage_rate(self, t: np.ndarray) -> np.ndarray:
        """dx/dt on the collocation polynomial at times t, shape (len(t), n)."""
        t = np.asarray(t, float).ravel()
        j, s = self.locate(t)
        L = lagrange_values(self.nodes, s)
        return np.einsum("qm,qmn->qn", L, self.stages[j]) / self.period

    def deflection(self, x: float | np.ndarray, t: float | np.ndarray | None = None,
                   derivative: int = 0) -> np.ndarray:
        """The rod's shape: v(x, t) over the span (``derivative`` 1: the slope
        v_x, 2: the curvature v_xx), dimensionless (over L, x in [0, 1]).

        Parameters
        ----------
        x : float or array
            Positions along the rod, in [0, 1].
        t : float or array, optional
            Times (default: the dense samples :attr:`t`).

        Returns
        -------
        ndarray, shape (len(t), len(x))

        Raises
        ------
        ParameterError
            The model has no spatial shape (a user's ForcedODE).
        """
        W = shape_weights_of(self.model)(np.atleast_1d(np.asarray(x, float)), derivative)   # (len(x), n)
        X = self._dense[1] if t is None else self.state(np.atleast_1d(np.asarray(t, float)))
        return X @ W.T

    @cached_property
    def span_amplitude(self) -> float:
        """max |v(x, t)| over the span and the period (a rod with a shape): the
        largest deflection anywhere, not only at mid-span (where the even modes
        have a node); as accurate as :attr:`amplitude` (:func:`span_extreme`)."""
        return span_extreme(self, 0)[0]

    def harmonics(self, kmax: int, component: int | None = None,
                  mode: int | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Amplitudes 2|c_n| and phases arg(c_n) of a signal for n = 0..kmax.

        The signal is the primary output (default), state ``component`` or
        modal coordinate ``mode``.  ``c_n = (1/P) int_0^P y(t) exp(-i n 2 pi t
        / P) dt`` with P the orbit's period, so n counts multiples of the
        orbit's base frequency (``Omega / k``).  The integral is
        :func:`harmonic_weights` (the package's one harmonic quadrature) on
        the collocation polynomial of the model's scheme.  The n = 0 entry is
        the mean |c_0| (not doubled).
        """
        kmax = check_int("kmax", kmax, 0)
        w = output_weights(self.model, component, mode)
        A, B = harmonic_weights(self.mesh_tau, self.mesh_h, self.ncol, kmax, self.scheme)
        cn = A @ (self.mesh_x[:-1] @ w) + np.einsum("knm,nm->k", B, self.stages @ w)
        amp = 2 * np.abs(cn)
        amp[0] = abs(cn[0].real)
        return amp, np.angle(cn)

    def harmonic(self, n: int, component: int | None = None, mode: int | None = None) -> float:
        """Amplitude 2|c_n| of the n-th harmonic of the base frequency Omega/k
        (of the primary output, state ``component`` or modal coordinate ``mode``)."""
        return float(self.harmonics(n, component, mode)[0][n])

    def as_dict(self) -> dict:
        return {
            "design": self.design.as_dict(), "omega": self.omega, "k": self.k,
            "period": self.period, "amplitude": self.amplitude, "norm": self.norm,
            "amplitude_fast": self.amplitude_fast,
            "stable": bool(self.stable), "multipliers": self.multipliers,
            "spectral_radius": self.spectral_radius, "ntst": self.ntst, "ncol": self.ncol,
            "iterations": self.iterations, "x0": self.x0,
            "harmonics": self.harmonics(6)[0],
        }


def build_orbit(system: System, cfg, omega: float, x: np.ndarray, K: np.ndarray,
                lin: Linearization, history, it: int, options: CollocationOptions,
                start: OrbitStart = OrbitStart.NONE) -> PeriodicOrbit:
    """The PeriodicOrbit of a converged collocation solution (``start``: where it came from)."""
    M = floquet.monodromy(lin.Phi)
    mults = floquet.multipliers(M)
    amp, norm = orbit_amplitude(system.mesh, x, K, system.ncol, system.model.output, system.scheme)
    return PeriodicOrbit(
        design=cfg, omega=float(omega), k=system.k, period=system.period(omega),
        mesh_tau=system.mesh.tau, mesh_h=system.mesh.h,
        mesh_x=np.vstack([x, x[:1]]), stages=K.reshape(system.ntst, system.ncol, system.n),
        monodromy=M, multipliers=mults, stable=bool(np.all(np.abs(mults) < 1.0)),
        amplitude_fast=amp, norm=norm, iterations=it, residuals=tuple(history), options=options,
        start=start)
