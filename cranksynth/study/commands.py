"""The computations behind the single commands of the CLI, with their JSON-ready data.

Each function checks its arguments, calls the numerical API and returns the
result objects with a dict of their numbers (SI columns where the rod is
known); :mod:`cranksynth.cli` only parses flags, calls one of these and
prints.  The same functions serve scripts that want a command's output as
data.
"""

from __future__ import annotations

import warnings

import numpy as np

from cranksynth.core.model import domain_text
from cranksynth.errors import ConvergenceError, ParameterError, check_finite, check_int, check_omega
from cranksynth.rod.stress import VALIDITY
from cranksynth.rod.units import NoUnits, RodUnits, units_of
from cranksynth.study import serialize as ser
from cranksynth.study import verdict as vd
from cranksynth.study.spec import tongue_bounds

#: The relative multiplier error beyond which the orbit command warns about its mesh.
#: The default mesh reaches 1e-11 relative or better on the rod's domain (xi = 0.5,
#: Omega = 1.5: a multiplier of 1268 agrees with a 4x finer mesh to 6e-12).
ORBIT_MESH_RTOL = 1e-6


def orbit_result(design, scales, omega: float, k: int | None = None) -> tuple[object, dict]:
    """The periodic orbit at one speed and its numbers (``command: "orbit"``).

    Returns
    -------
    (PeriodicOrbit, dict)
        The dict holds ``orbit.as_dict()``, the dense samples t, v, vdot,
        ``period_one_repeated`` (a period-k solve that converged to the
        period-1 orbit), ``mesh_error`` (the Richardson estimate of the
        multipliers' error, :func:`~cranksynth.core.collocation.mesh_error_estimate`)
        and, for an SI rod, ``rpm`` and ``amplitude_mm``.

    Warns
    -----
    MeshWarning
        The multipliers' estimated error exceeds :data:`ORBIT_MESH_RTOL` of
        the largest one (or of 1).
    """
    from cranksynth.core.collocation import MeshWarning, mesh_error_estimate, periodic_orbit

    if k is not None:
        check_int("--k", k, 1)
    orb = periodic_orbit(design, omega, k=k)
    # one orbit is printed as the answer: its multipliers are checked against a mesh of
    # half the intervals (a re-solve from the orbit, a few Newton steps) and a mesh too
    # coarse for them is said, not printed as if converged
    err = mesh_error_estimate(orb)
    scale = max(1.0, orb.spectral_radius)
    if not err <= ORBIT_MESH_RTOL * scale:
        warnings.warn(f"the mesh of ntst={orb.ntst} may be too coarse at Omega={omega:g}: the multipliers "
                      f"(largest {scale:.4g}) are uncertain by about {err:.1e}, more than "
                      f"{ORBIT_MESH_RTOL:.0e} relative", MeshWarning, stacklevel=2)
    units = units_of(scales)
    data = {"command": "orbit", **orb.as_dict(), "t": orb.t, "v": orb.v, "vdot": orb.vdot,
            "period_one_repeated": ser.period_one_repeated(orb), "mesh_error": err}
    if scales is not None:
        data["rpm"] = units.rpm(omega)
        data["amplitude_mm"] = units.mm(orb.amplitude)
        data["harmonics_mm"] = [units.mm(a) for a in orb.harmonics(6)[0]]
        if scales.has_section:
            from cranksynth.rod.stress import peak_stress

            data["stress"] = ser.stress_data(peak_stress(orb, scales))
    data["validity"] = VALIDITY
    data["beyond_validity"] = bool(orb.amplitude > VALIDITY)
    return orb, data


def response_result(design, scales, lo: float, hi: float, pd_branches: bool = False,
                    pd_max_steps: int = 2000, progress=None, pd_progress=None) -> tuple[object, list, dict]:
    """The frequency response over [lo, hi] (and the period-2 branches) with its numbers.

    Returns
    -------
    (Branch, list of (SpecialPoint, Branch), dict)
    """
    from cranksynth.core.continuation import ContinuationOptions, frequency_response, period_doubled_branches

    check_int("--pd-max-steps", pd_max_steps, 1)
    br = frequency_response(design, omega=(lo, hi), progress=progress)
    pd_list = []
    if pd_branches:
        pd_list = period_doubled_branches(br, (lo, hi), ContinuationOptions(max_steps=pd_max_steps))
    data = {"command": "response", "design": design.as_dict(), "omega_range": [lo, hi],
            "complete": br.complete, "branch": br.as_dict(),
            "pd_branches": [{"from": pd.label, "from_omega": pd.omega, "branch": b.as_dict()}
                            for pd, b in pd_list]}
    units = units_of(scales)
    if scales is not None:
        data["rpm_range"] = [units.rpm(lo), units.rpm(hi)]
        data["special_points_si"] = [ser.point_data(sp, units) for sp in br.special_points]
    checks = end_checks(design, (lo, hi), units)
    data["end_checks"] = checks
    data["unstable_intervals"] = vd.unstable_bands(br, units, checks)
    data["fold_regions"] = vd.fold_regions(br, units, checks)
    data["validity"] = VALIDITY
    data["beyond_validity"] = [{"branch": name, "max_amplitude": float(np.max(b.amplitude)),
                                "max_amplitude_mm": units.mm(float(np.max(b.amplitude)))}
                               for name, b in [("period-1", br)] + [(f"period-2 from {pd.label}", b2)
                                                                    for pd, b2 in pd_list]
                               if len(b) and float(np.max(b.amplitude)) > VALIDITY]
    return br, pd_list, data


def no_tongue_reason(iv) -> str:
    """Why there is no PD point to continue, from the interval's status (the response at
    ``near`` is stable only where the status says so)."""
    from cranksynth.core.continuation import IntervalStatus

    if iv is None:
        return "the instability interval was not computed: no period doubling to continue"
    if iv.status is IntervalStatus.NO_INTERVAL:
        return "the response at the parametric resonance is stable: no period doubling to continue"
    if iv.status is IntervalStatus.BOUND:
        lo, hi = iv.omega_range
        return (f"the response at Omega = {iv.near:g} is period-doubling unstable, and neither period "
                f"doubling bounding that instability was found in the searched range Omega {lo:.4g} to "
                f"{hi:.4g}: no located period doubling to continue")
    return (f"the response at Omega = {iv.near:g} is unstable for another reason than period doubling: "
            "no period doubling to continue")


def end_checks(design, omegas, units: RodUnits | NoUnits) -> list[dict]:
    """The orbit found from rest (``periodic_orbit`` with its default starts, as
    ``cranksynth orbit`` finds it) at each speed of ``omegas`` (the ends of a response's
    range), as :func:`~cranksynth.study.verdict.end_check` records: a branch can reach an
    end of its range on another orbit (inside a fold region), and the bands and the peak
    there are checked against these."""
    from cranksynth.core.collocation import periodic_orbit

    out = []
    for w in omegas:
        try:
            orb = periodic_orbit(design, float(w))
        except ConvergenceError:
            orb = None
        out.append(vd.end_check(float(w), orb, units))
    return out


#: Columns of :func:`branch_table` (one row per branch point and per special point, in order
#: along each branch: the table an AUTO user reads in fort.7).
CSV_COLUMNS = ["branch", "k", "run", "point", "type", "label", "omega", "rpm", "amplitude", "amplitude_mm",
               "stable", "spectral_radius", "multipliers"]


def branch_table(branches: list[tuple[str, object]], scales=None) -> list[list]:
    """Rows of :data:`CSV_COLUMNS` for named branches: each point of each branch, with its
    located special points inserted after the point they follow (type LP/PD/NS/BP, a label)."""
    units = units_of(scales)
    rows = []
    for name, br in branches:
        run_of = np.zeros(len(br), int)
        for j, seg in enumerate(br.segments):
            run_of[seg.start:seg.stop] = j
        after: dict[int, list] = {}
        for sp in br.special_points:
            after.setdefault(int(sp.index), []).append(sp)

        def mult_text(m) -> str:
            return " ".join(f"{complex(z).real:.10g}{complex(z).imag:+.10g}j" for z in np.asarray(m))

        for i in range(len(br)):
            rho = float(np.abs(br.multipliers[i]).max())
            rows.append([name, br.k, int(run_of[i]), i, "", "", float(br.omega[i]), units.rpm(br.omega[i]),
                         float(br.amplitude[i]), units.mm(br.amplitude[i]), bool(br.stable[i]), rho,
                         mult_text(br.multipliers[i])])
            for sp in after.get(i, []):
                m = np.asarray(sp.multipliers)
                rows.append([name, br.k, int(run_of[i]), i, sp.kind, sp.label, float(sp.omega),
                             units.rpm(sp.omega), float(sp.amplitude), units.mm(sp.amplitude), "",
                             float(np.abs(m).max()) if m.size else None, mult_text(m)])
    return rows


def check_tongue_args(design, parameter: str, value_range, near: float, omega,
                      max_steps: int | None = None) -> tuple:
    """Validate a tongue request before any work: ((lo, hi) of the parameter, (lo, hi) in
    Omega, near).

    Without ``value_range`` the parameter's bounds are
    :func:`~cranksynth.study.spec.tongue_bounds`' (0 .. 3 x its value; xi at most
    0.99, the others at least 1) clipped to the parameter's domain
    (:func:`~cranksynth.core.continuation.domain_bounds`: eta's (0, 0.2]).

    Raises
    ------
    ParameterError
        ``--param`` not a parameter of the design's model, ``--range`` not 0 <= LO < HI
        inside the parameter's domain (HI < 1 for xi, <= 0.2 for eta), ``--near`` not a
        speed inside the Omega range, ``--max-steps`` not 1..200000.
    """
    from cranksynth.core.continuation import domain_bounds
    from cranksynth.core.continuation.options import MAX_STEPS

    params = design.model.design_parameters
    if parameter not in params:
        raise ParameterError("--param", parameter, f"one of {', '.join(params)}")
    if max_steps is not None:
        check_int("--max-steps", max_steps, 1, MAX_STEPS)
    d_lo, d_hi, lo_open, hi_open = design.model.domain(parameter)
    if value_range is not None:
        lo, hi = (check_finite("--range", v) for v in value_range)
        bottom = max(0.0, d_lo)          # an open end is approached by the curve itself
        top_ok = hi < d_hi or (hi == d_hi and not hi_open)
        if not (bottom <= lo < hi and top_ok):
            top = "" if d_hi == np.inf else f" {'<' if hi_open else '<='} {d_hi:g}"
            raise ParameterError("--range", value_range, f"LO HI with {bottom:g} <= LO < HI{top} "
                                 f"({parameter} in {domain_text((d_lo, d_hi, lo_open, hi_open))})")
    near = check_omega(near, "--near")
    bounds, om = tongue_bounds(design, parameter, near, value_range, omega)
    if value_range is None:
        bounds = domain_bounds(design, parameter, bounds)
    if not om[0] < near < om[1]:
        raise ParameterError("--near", near, f"inside the Omega range ({om[0]:g}, {om[1]:g})")
    return bounds, om, near


def tongue_result(design, scales, parameter: str = "xi", value_range=None, near: float = 2.0,
                  omega=None, max_steps: int | None = None, progress=None) -> tuple[object, object, dict]:
    """The instability interval near ``near`` and the PD curve (tongue) in (Omega, parameter).

    The same computation as :func:`cranksynth.tongue` with these bounds, speeds and
    ``TongueOptions(max_steps=max_steps)``: :func:`~cranksynth.instability_width`, then
    :func:`~cranksynth.special_point_curve` from its first period doubling.

    Parameters
    ----------
    max_steps : int, optional
        Steps of each direction of the curve, 1..200000 (default
        ``TongueOptions.max_steps``, 2000): the curve's cost (tenths of a second a point
        for the distributed rod).
    progress : callable, optional
        Called with Omega after each accepted step of the curve.

    Returns
    -------
    (InstabilityInterval, Branch, dict)
        ``dict["tongue"]`` has ``covered`` (the ranges of Omega and of the parameter
        the curve's points span, and in rpm for an SI rod), ``max_steps`` and
        ``complete`` (every run ended at the bounds: checked from the runs, false
        when one stopped at the step limit or failed).

    Raises
    ------
    ParameterError
        See :func:`check_tongue_args`.
    ConvergenceError
        No period doubling near ``near`` (nothing to continue).
    """
    from cranksynth.core.continuation import TongueOptions, instability_width, special_point_curve

    bounds, om, near = check_tongue_args(design, parameter, value_range, near, omega, max_steps)
    options = TongueOptions() if max_steps is None else TongueOptions(max_steps=max_steps)
    iv = instability_width(design, near=near)
    start = iv.pd1 or iv.pd2
    if start is None:
        raise ConvergenceError(f"no tongue to continue near Omega={near:g}: {no_tongue_reason(iv)}")
    cv = special_point_curve(start, parameter, bounds, omega=om, options=options, progress=progress)
    units = units_of(scales)
    t = ser.tongue_data(cv, design, bounds, om, units)
    w_lo, w_hi = float(np.min(cv.omega)), float(np.max(cv.omega))
    t["covered"] = {"omega": [w_lo, w_hi], "values": list(cv.covered),
                    "rpm": None if scales is None else [units.rpm(w_lo), units.rpm(w_hi)]}
    t["max_steps"] = options.max_steps
    data = {"command": "tongue", "design": design.as_dict(), "instability": ser.instability_data(iv, units),
            "tongue": t, "start": start.label}
    return iv, cv, data


#: Crank orders drawn on a Campbell diagram by default (the dissertation's
#: superharmonics are orders 2 and 3; order 1 is the primary resonance).
CAMPBELL_ORDERS = (1, 2, 3, 4)


def modal_result(design, scales, omega_range: tuple[float, float], orders=CAMPBELL_ORDERS,
                 samples: int = 60, modes_shown: int | None = None, convergence=None,
                 near: float | None = 2.0, known: dict | None = None) -> tuple[object, object, dict]:
    """Natural frequencies, the Campbell diagram and (optionally) modal convergence.

    Parameters
    ----------
    design : Design
    scales : RodUnits or None
    omega_range : (float, float)
        Crank speeds (frequency ratio), 0 < lo < hi.
    orders : tuple of int
        Crank orders k of the lines k Omega.
    samples : int
        Speeds of the Campbell diagram (2..2000).
    modes_shown : int, optional
        Modes whose frequencies are drawn: at least the design's; default
        one more than the design's (up to 12), so that a crossing with a mode
        the design's model leaves out is seen and named.
    convergence : tuple of int, optional
        Numbers of modes for :func:`~cranksynth.rod.modal.modal_convergence` (None: not
        computed): the Galerkin rod with N modes, 1..12, or for the distributed rod
        its own model discretized for N modes, 1..8 (a frequency response per N:
        seconds a point, so a narrow band).
    near : float or None
        A speed inside the principal parametric interval (convergence widths).
    known : dict, optional
        Responses and intervals computed already, as
        :func:`~cranksynth.rod.modal.modal_convergence` takes them.

    Returns
    -------
    (Campbell, ModalConvergence or None, dict)
        The dict has the frequencies at rest (and in Hz for an SI rod), every
        crossing with its rpm and whether the design's model includes the
        mode (``modelled``), and the convergence rows.
    """
    from cranksynth.rod import distributed_model as continuum
    from cranksynth.rod.modal import campbell, max_modes, modal_convergence, natural_frequencies, with_modes

    lo, hi = (check_omega(w, "omega") for w in omega_range)
    if not lo < hi:
        raise ParameterError("omega", list(omega_range), "LO HI with 0 < LO < HI")
    n_model = int(design.modes)
    dist = bool(getattr(design, "distributed", False))
    if dist and convergence is not None:
        # modal_convergence takes 1..12; the distributed rod resolves at most continuum.MAX_MODES
        for m in convergence:
            check_int("convergence", m, 1, continuum.MAX_MODES)
    # the distributed rod shows its own modes by default (one more is another discretization)
    top = max_modes(design)
    shown = (n_model if dist else min(n_model + 1, top)) if modes_shown is None else check_int(
        "modes_shown", modes_shown, n_model, top)
    seen = design if shown == n_model else with_modes(design, shown)
    # the distributed rod's Campbell lines are its transverse (flexural) modes; the axial
    # frequencies are listed beside them
    kind = "transverse" if dist else "all"
    cb = campbell(seen, omega=(lo, hi), samples=samples, orders=tuple(orders), kind=kind)
    conv = None
    if convergence is not None:
        conv = modal_convergence(design, omega=(lo, hi), modes=tuple(convergence), near=near, known=known)
    units = units_of(scales)
    rest = natural_frequencies(seen, 0.0, kind)
    data = {"command": "modal", "design": design.as_dict(), "omega_range": [lo, hi],
            "model_modes": n_model, "modes_shown": shown, "campbell": cb.as_dict(),
            "at_rest": [ser.finite(f) for f in rest],
            "crossings": [{"order": c.order, "mode": c.mode, "omega": ser.finite(c.omega),
                           "rpm": units.rpm(c.omega), "frequency": ser.finite(c.frequency),
                           "modelled": c.mode <= n_model} for c in cb.crossings]}
    if dist:
        data["at_rest_axial"] = [ser.finite(f) for f in natural_frequencies(seen, 0.0, "axial")]
    if scales is not None:
        hz = scales.omega_1t / (2.0 * np.pi)
        data["at_rest_hz"] = [ser.finite(f * hz) for f in rest]
        if dist:
            data["at_rest_axial_hz"] = [ser.finite(f * hz) for f in data["at_rest_axial"]]
        data["rpm_range"] = [units.rpm(lo), units.rpm(hi)]
        data["rpm_at_omega_1"] = units.rpm(1.0)
    if conv is not None:
        # a width with an end beyond the search range is a lower bound (its status says "bound")
        width_rpm = {str(m): (None if iv is None else units.rpm_width(iv.width))
                     for m, iv in conv.widths.items()}
        data["convergence"] = {**conv.as_dict(), "model": with_modes(design, 1).variant,
                               "rows": [{**row, "rpm": {n: units.rpm(w) for n, w in row["omega"].items()}}
                                        for row in conv.rows],
                               "new_points": _new_points(conv), "width_rpm": width_rpm}
    return cb, conv, data


def _new_points(conv) -> list[dict]:
    """Special points of the largest N that the smallest N does not have."""
    first = str(conv.modes[0])
    return [{"kind": row["kind"], "label": row["label"], "omega": row["omega"][str(conv.modes[-1])]}
            for row in conv.rows if row["omega"][first] is None]
