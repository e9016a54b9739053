"""Matplotlib figures in the dissertation's style (Agg backend, no display).

Every function returns the :class:`matplotlib.figure.Figure` it drew on and
never calls ``plt.show``; save it with :func:`cranksynth.files.save_figure`
(atomic) or ``fig.savefig``.  Frequency responses follow chapter 6 of the
dissertation (Figs. 6.1, 6.4-6.6, 6.12, 6.13): amplitude max |v| against
Omega, stable parts solid, unstable parts dashed, bifurcation points marked
and labelled (LP1, PD1, ...).
"""

from __future__ import annotations

from collections.abc import Sequence

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

#: Line style of stable and unstable parts of a branch.
STABLE_STYLE = "-"
UNSTABLE_STYLE = "--"

#: Marker per special-point kind.
MARKERS = {"LP": "o", "PD": "s", "NS": "^", "BP": "D"}


def plot_trajectory(tr, ax=None):
    """v(t) of a :class:`~cranksynth.core.simulate.Trajectory`; returns the figure."""
    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 3.2))
    else:
        fig = ax.figure
    ax.plot(tr.t, tr.v, lw=0.8)
    ax.set_xlabel("dimensionless time t")
    ax.set_ylabel("v = v_mid / L")
    d = tr.design
    ax.set_title(f"{design_label(d)}, Omega={tr.omega:g}", fontsize=9)
    fig.tight_layout()
    return fig


def design_label(d) -> str:
    """Short text of a configured system for titles and legends:
    "S=0.5, xi=0.01, mu2=0.02" for the rod."""
    return d.label()


def plot_orbit(orbit, axes=None):
    """A periodic orbit: v(t) over one period, and its Floquet multipliers.

    Parameters
    ----------
    orbit : PeriodicOrbit
        From :func:`cranksynth.periodic_orbit` (or ``SpecialPoint.orbit``,
        ``Branch.orbit(i)``).
    axes : pair of matplotlib Axes, optional
        Where to draw (time trace, multiplier plane); default a new figure
        with two panels.

    Returns
    -------
    matplotlib.figure.Figure
        Left panel v(t) for t in [0, period]; right panel the unit circle
        with the multipliers (crosses), equal aspect.

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.plotting import plot_orbit
    >>> fig = plot_orbit(cs.periodic_orbit(cs.case(5), omega=1.5))
    >>> len(fig.axes)
    2
    """
    if axes is None:
        fig, (ax_t, ax_m) = plt.subplots(1, 2, figsize=(9, 3.4),
                                         gridspec_kw={"width_ratios": [2.2, 1]})
    else:
        ax_t, ax_m = axes
        fig = ax_t.figure
    ax_t.plot(orbit.t, orbit.v, lw=1.0, color="k")
    ax_t.axhline(0.0, color="0.7", lw=0.5)
    ax_t.set_xlim(0.0, orbit.period)
    ax_t.set_xlabel("dimensionless time t")
    ax_t.set_ylabel("v = v_mid / L")
    ax_t.set_title(f"{design_label(orbit.design)}, Omega={orbit.omega:.6g}, k={orbit.k}: "
                   f"max|v|={orbit.amplitude:.4g}", fontsize=8)

    th = np.linspace(0.0, 2 * np.pi, 361)
    ax_m.plot(np.cos(th), np.sin(th), color="0.5", lw=0.8)
    ax_m.axhline(0.0, color="0.85", lw=0.5)
    ax_m.axvline(0.0, color="0.85", lw=0.5)
    mu = np.asarray(orbit.multipliers, complex)
    ax_m.plot(mu.real, mu.imag, "x", color="tab:blue" if orbit.stable else "tab:red", ms=8, mew=1.5)
    r = max(1.1, 1.1 * float(np.abs(mu).max()) if mu.size else 1.1)
    ax_m.set_xlim(-r, r)
    ax_m.set_ylim(-r, r)
    ax_m.set_aspect("equal")
    ax_m.set_xlabel("Re")
    ax_m.set_ylabel("Im")
    ax_m.set_title(f"Floquet multipliers ({'stable' if orbit.stable else 'unstable'})", fontsize=8)
    fig.tight_layout()
    return fig


def stability_segments(stable: np.ndarray) -> list[tuple[int, int, bool]]:
    """Runs of equal stability along a branch, as (start, stop, stable).

    ``stop`` is exclusive, but each run except the last is extended by one
    point (``stop = next start + 1``) so that consecutive segments join at
    the point where stability changes.

    Examples
    --------
    >>> stability_segments(np.array([True, True, False, False, True]))
    [(0, 3, True), (2, 5, False), (4, 5, True)]
    """
    s = np.asarray(stable, bool)
    n = len(s)
    if n == 0:
        return []
    cuts = np.flatnonzero(s[1:] != s[:-1]) + 1
    starts = np.concatenate([[0], cuts])
    ends = np.concatenate([cuts, [n]])
    return [(int(a), int(min(b + 1, n)), bool(s[a])) for a, b in zip(starts, ends, strict=True)]


def branch_pieces(branch) -> list[tuple[int, int]]:
    """Index ranges (start, stop) of the continuous polylines of a branch:
    its segments, a joined segment merged into the one before (drawn
    through), the others apart (a gap between two runs): :meth:`Branch.runs
    <cranksynth.core.continuation.result.Branch.runs>`."""
    return branch.runs()


def _as_list(x) -> list:
    if x is None:
        return []
    if isinstance(x, (list, tuple)):
        return list(x)
    return [x]


def special_label(sp, k: int = 1) -> str:
    """The label drawn at a special point: "PD1", or "LP1 (2T)" on a period-2 branch."""
    lab = sp.label or sp.kind
    return lab if k == 1 else f"{lab} ({k}T)"


def _labels_and_colors(label, color, n: int) -> tuple[list, list]:
    """One legend label and one colour per branch (see :func:`plot_branch`)."""
    if label is None:
        labels = [None] * n
    elif isinstance(label, str):
        labels = [label] + [""] * (n - 1)
    else:
        labels = list(label)
    if len(labels) != n:
        raise ValueError(f"label: {len(labels)} labels for {n} branches")
    if color is None or isinstance(color, str) or np.ndim(color) == 1 and len(color) in (3, 4) \
            and not isinstance(color[0], str):
        colors = [color] * n
    else:
        colors = list(color)
    if len(colors) != n:
        raise ValueError(f"color: {len(colors)} colors for {n} branches")
    return labels, colors


def plot_branch(branch_or_list, ax=None, special: bool = True, label=None, color=None,
                kinds: Sequence[str] = ("LP", "PD", "NS", "BP"), annotate: bool = True,
                legend: bool | None = None, lw: float = 1.2):
    """Frequency-response curve(s): amplitude against Omega, dissertation style.

    Parameters
    ----------
    branch_or_list : Branch or sequence of Branch
        Branches from :func:`cranksynth.frequency_response` or
        :func:`cranksynth.period_doubled_branch`; several (e.g. the period-1
        response and its period-2 branches, or several cases) share one axis.
    ax : matplotlib Axes, optional
        Draw into this axis (default: a new figure).
    special : bool
        Mark the special points (LP circles, PD squares, NS triangles, BP
        diamonds) and, with ``annotate``, write their labels next to them.
    label : str or sequence of str, optional
        Legend entries.  A sequence gives one per branch (``""``: none).  A
        single string labels the first branch only (the others are taken as
        parts of the same response and get no entry).  Default: the design
        for a period-1 branch, "period-k" for the others.
    color : color or sequence of colors, optional
        One colour for all, or one per branch; default matplotlib's colour
        cycle, one colour per branch.
    kinds : sequence of str
        Special-point kinds to draw.
    annotate : bool
        Write the labels (``sp.label``; with " (kT)" on period-k branches, k > 1).
    legend : bool, optional
        Draw a legend; default when any branch has a label.
    lw : float
        Line width.

    Returns
    -------
    matplotlib.figure.Figure

    Notes
    -----
    A branch is drawn run by run (:func:`branch_pieces`: a frequency
    response continued from both ends has a gap between its runs), each cut
    into pieces of equal stability (:func:`stability_segments`); stable runs are drawn with
    :data:`STABLE_STYLE` (solid) and unstable runs with
    :data:`UNSTABLE_STYLE` (dashed).  Each line carries ``gid`` ``"stable"``
    or ``"unstable"`` so that tests and callers can find them.  The amplitude
    on the curve is max |v| on the collocation polynomial
    (``Branch.amplitude``); special points are drawn at their refined
    amplitude.

    Examples
    --------
    >>> import cranksynth as cs
    >>> from cranksynth.plotting import plot_branch
    >>> br = cs.frequency_response(cs.case(5), omega=(0.8, 1.1))
    >>> fig = plot_branch(br)
    >>> sorted(t.get_text() for t in fig.axes[0].texts)
    ['LP1', 'LP2']
    """
    branches = _as_list(branch_or_list)
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
    else:
        fig = ax.figure
    labels, colors = _labels_and_colors(label, color, len(branches))
    cycle = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["k"])
    any_label = False
    for br, lab, col in zip(branches, labels, colors, strict=True):
        if col is None:
            # one cycle colour per branch, continuing across calls on the same axis
            n = getattr(ax, "_cranksynth_nbranch", 0)
            col = cycle[n % len(cycle)]
            ax._cranksynth_nbranch = n + 1
        if lab is None:
            lab = design_label(br.design) if br.k == 1 else f"period-{br.k}"
        x = np.asarray(br.omega if br.parameter == "omega" else br.values)
        y = np.asarray(br.amplitude)
        first = True
        for p0, p1 in branch_pieces(br):
            for a, b, st in stability_segments(br.stable[p0:p1]):
                ax.plot(x[p0 + a:p0 + b], y[p0 + a:p0 + b], STABLE_STYLE if st else UNSTABLE_STYLE,
                        color=col, lw=lw, gid="stable" if st else "unstable",
                        label=lab if (first and lab) else "_nolegend_")
                first = False
        any_label = any_label or bool(lab)
        if not special:
            continue
        for sp in br.special_points:
            if sp.kind not in kinds:
                continue
            xs = sp.omega if br.parameter == "omega" else sp.value
            ys = sp.amplitude if np.isfinite(sp.amplitude) else np.nan
            ax.plot([xs], [ys], MARKERS.get(sp.kind, "o"), mfc="white", mec=col, mew=1.2, ms=5,
                    gid=f"special:{sp.kind}", label="_nolegend_", zorder=3)
            if annotate:
                ax.annotate(special_label(sp, br.k), (xs, ys), xytext=(4, 4),
                            textcoords="offset points", fontsize=7, color=col)
    pname = "Omega" if all(b.parameter == "omega" for b in branches) else branches[0].parameter
    ax.set_xlabel(pname if pname != "Omega" else "frequency ratio Omega")
    ax.set_ylabel("amplitude max |v|")
    ax.set_ylim(bottom=0.0)
    if legend or (legend is None and any_label):
        ax.legend(fontsize=7, frameon=False)
    fig.tight_layout()
    return fig


def _perimeter(p: tuple[float, float], box: tuple[float, float, float, float]) -> float:
    """Position of a point on the box's perimeter, counter-clockwise from (x0, y0):
    [0, 1) bottom, [1, 2) right, [2, 3) top, [3, 4) left (each edge normalized)."""
    x0, x1, y0, y1 = box
    x, y = p
    fx, fy = (x - x0) / (x1 - x0), (y - y0) / (y1 - y0)
    d = {"bottom": abs(fy), "right": abs(1 - fx), "top": abs(1 - fy), "left": abs(fx)}
    edge = min(d, key=d.get)
    fx, fy = min(max(fx, 0.0), 1.0), min(max(fy, 0.0), 1.0)
    return {"bottom": fx, "right": 1 + fy, "top": 2 + (1 - fx), "left": 3 + (1 - fy)}[edge]


def _perimeter_point(s: float, box: tuple[float, float, float, float]) -> tuple[float, float]:
    x0, x1, y0, y1 = box
    s = s % 4.0
    e, f = int(s), s - int(s)
    if e == 0:
        return x0 + f * (x1 - x0), y0
    if e == 1:
        return x1, y0 + f * (y1 - y0)
    if e == 2:
        return x1 - f * (x1 - x0), y1
    return x0, y1 - f * (y1 - y0)


def _walk(s_from: float, s_to: float, direction: int, box) -> list[tuple[float, float]]:
    """Points along the perimeter from s_from to s_to (ccw: direction +1), corners included."""
    pts = []
    if direction > 0:
        end = s_to if s_to >= s_from else s_to + 4.0
        corners = [c for c in range(int(np.floor(s_from)) + 1, int(np.ceil(end))) if s_from < c < end]
    else:
        end = s_to if s_to <= s_from else s_to - 4.0
        corners = [c for c in range(int(np.ceil(s_from)) - 1, int(np.floor(end)), -1) if end < c < s_from]
    for c in corners:
        pts.append(_perimeter_point(float(c), box))
    pts.append(_perimeter_point(end, box))
    return pts


def tongue_polygon(omega, values, box: tuple[float, float, float, float],
                   inside: tuple[float, float] | None = None) -> np.ndarray:
    """The region a PD (or LP) curve encloses inside the plotting box, as a closed polygon.

    A tongue continued until it leaves the box is an open curve: the region
    it bounds is closed along the box's edges, not by a straight chord
    between its ends (a chord cuts through the unstable region when the
    curve leaves through the Omega bounds).  Of the two ways round the box,
    the one whose polygon contains ``inside`` (a point known to lie in the
    region, e.g. the middle of the instability interval at the design) is
    taken; without it, the smaller one.

    Parameters
    ----------
    omega, values : array_like
        The curve's points in order (Omega, parameter).
    box : (omega_lo, omega_hi, value_lo, value_hi)
    inside : (float, float), optional

    Returns
    -------
    (m, 2) ndarray
        The polygon's vertices (the first not repeated at the end).
    """
    from matplotlib.path import Path

    pts = np.column_stack([np.asarray(omega, float), np.asarray(values, float)])
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 3:
        return pts
    x0, x1, y0, y1 = box
    span = max(x1 - x0, y1 - y0)
    closed = np.hypot(*((pts[0] - pts[-1]) / [x1 - x0, y1 - y0])) < 1e-6 * span
    if closed:
        return pts
    s_a = _perimeter(tuple(pts[0]), box)
    s_b = _perimeter(tuple(pts[-1]), box)
    options = []
    for direction in (+1, -1):
        poly = np.vstack([pts, np.array(_walk(s_b, s_a, direction, box))])
        options.append(poly)
    if inside is not None:
        for poly in options:
            if Path(poly).contains_point(inside):
                return poly

    def area(p):
        x, y = p[:, 0], p[:, 1]
        return 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))

    return min(options, key=area)


def plot_tongue(data: dict, rpm=None, ax=None):
    """An instability tongue: the PD (or LP) curve in (Omega, parameter), its inside shaded.

    Parameters
    ----------
    data : dict
        ``{"tongue": ..., "instability": ...}`` as
        :func:`cranksynth.study.tongue_data` and
        :func:`cranksynth.study.instability_data` give them (what
        ``cranksynth tongue --json`` writes).
    rpm : RodUnits or float, optional
        Adds a crank-speed axis in rpm on top: the rod's RodUnits, or the crank
        speed [rpm] at Omega = 1.
    ax : matplotlib Axes, optional

    Returns
    -------
    matplotlib.figure.Figure or None
        None when the data hold no curve.

    Notes
    -----
    The shading is :func:`tongue_polygon`: the curve closed along the plot's
    bounds on the side that holds the middle of the design's instability
    interval (the parametrically unstable side); a curve that is not
    ``complete`` (a run stopped before the bounds) is drawn unshaded.
    """
    t = data.get("tongue") or {}
    if not t.get("available") or not t.get("omega"):
        return None
    if ax is None:
        fig, ax = plt.subplots(figsize=(7.6, 4.4))
    else:
        fig = ax.figure
    w = np.array(t["omega"], float)
    q = np.array(t["values"], float)
    box = (*t["omega_bounds"], *t["bounds"])
    iv = data.get("instability") or {}
    par = t["parameter"]
    inside = None
    if iv.get("pd1") and iv.get("pd2"):
        inside = (0.5 * (iv["pd1"]["omega"] + iv["pd2"]["omega"]), t["design_value"])
    elif iv.get("near") is not None and iv.get("status") in ("complete", "bound"):
        inside = (iv["near"], t["design_value"])
    if t.get("complete", True):
        poly = tongue_polygon(w, q, box, inside)
        ax.fill(poly[:, 0], poly[:, 1], color="tab:red", alpha=0.12, lw=0, gid="tongue-inside",
                label="parametrically unstable")
    else:
        # a run stopped before the bounds: closing the curve along the box would claim
        # instability where nothing was computed
        ax.plot([], [], " ", label="curve stopped before the bounds: inside not shaded")
    ax.plot(w, q, color="tab:red", lw=1.4, label=f"{t.get('kind', 'PD')} curve (boundary of the tongue)")
    ax.axhline(t["design_value"], color="k", lw=0.8, ls="--",
               label=f"this design: {par} = {t['design_value']:.4g}")
    for key in ("pd1", "pd2"):
        if iv.get(key):
            ax.plot([iv[key]["omega"]], [t["design_value"]], "s", mfc="white", mec="tab:purple", ms=6)
            ax.annotate(iv[key]["label"], (iv[key]["omega"], t["design_value"]), xytext=(4, 4),
                        textcoords="offset points", fontsize=7)
    if t.get("tip"):
        ax.plot([t["tip"]["omega"]], [t["tip"]["value"]], "v", color="tab:red", ms=7,
                label=f"tip: {par} = {t['tip']['value']:.4g} at Omega = {t['tip']['omega']:.4g}")
    ax.set_xlabel("frequency ratio Omega")
    ax.set_ylabel(f"{par}" + (" = r / L" if par == "xi" else ""))
    ax.set_xlim(box[0], box[1])
    ax.set_ylim(box[2], box[3])
    ax.legend(fontsize=7, frameon=False, loc="upper right")
    if rpm is not None:
        rpm_axis(ax, rpm.rpm_from_omega(1.0) if hasattr(rpm, "rpm_from_omega") else float(rpm))
    ax.grid(alpha=0.25, lw=0.5)
    fig.tight_layout()
    return fig


def plot_campbell(cb, rpm=None, ax=None, modelled: int | None = None):
    """The Campbell diagram: natural frequencies and crank-order lines against speed.

    Parameters
    ----------
    cb : Campbell
        From :func:`cranksynth.campbell` (or its ``as_dict()``).
    rpm : RodUnits or float, optional
        Adds a top axis in rpm (a RodUnits, or the rpm at Omega = 1).
    ax : matplotlib Axes, optional
    modelled : int, optional
        Modes the analysed model includes; frequencies of the modes beyond
        are drawn dashed and their crossings as open circles.

    Returns
    -------
    matplotlib Figure
    """
    d = cb if isinstance(cb, dict) else cb.as_dict()
    w = np.asarray(d["omega"], float)
    F = np.asarray(d["frequencies"], float).reshape(len(w), -1)
    if ax is None:
        fig, ax = plt.subplots(figsize=(6.4, 4.2))
    else:
        fig = ax.figure
    top = max(float(F.max()) * 1.08, float(max(d["orders"]) * w[0]))
    for j in range(F.shape[1]):
        extra = modelled is not None and j + 1 > modelled
        ax.plot(w, F[:, j], color=f"C{j % 10}", lw=1.6, ls="--" if extra else "-",
                label=f"mode {j + 1}" + (" (not in the model)" if extra else ""))
    for k in d["orders"]:
        ax.plot(w, k * w, color="0.55", lw=0.8)
        xe = min(w[-1], top / k)
        ax.annotate(f"{k}x", (xe, k * xe), fontsize=7, color="0.35", xytext=(-4, -4),
                    textcoords="offset points", ha="right", va="top")
    for c in d["crossings"]:
        extra = modelled is not None and c["mode"] > modelled
        ax.plot([c["omega"]], [c["frequency"]], "o", ms=5, color="C3",
                mfc="white" if extra else "C3")
    ax.set_xlim(w[0], w[-1])
    ax.set_ylim(0.0, top)
    ax.set_xlabel("Omega (crank speed / first flexural frequency)")
    ax.set_ylabel("natural frequency / omega_1t")
    ax.legend(fontsize=7, loc="lower right", framealpha=0.9)
    if rpm is not None:
        rpm_axis(ax, rpm.rpm_from_omega(1.0) if hasattr(rpm, "rpm_from_omega") else float(rpm))
    ax.grid(alpha=0.25, lw=0.5)
    fig.tight_layout()
    return fig


def rpm_axis(ax, rpm_at_omega_1: float) -> None:
    """A secondary top axis in crank speed [rpm] (rpm = Omega x ``rpm_at_omega_1``)."""
    k = float(rpm_at_omega_1)
    sec = ax.secondary_xaxis("top", functions=(lambda w: w * k, lambda r: r / k))
    sec.set_xlabel("crank speed [rpm]", fontsize=8)
    sec.tick_params(labelsize=7)
