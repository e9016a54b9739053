"""The report's figures (matplotlib, Agg).

Each figure function takes the study's ``data`` dict and ``objects`` (see
:class:`cranksynth.study.StudyResult`) and returns a Figure, or None when
its section has nothing to draw.  The curves of the frequency responses are
drawn with :func:`cranksynth.plotting.plot_branch`; everything else is
drawn from the numbers in ``data`` (which are written to data.json).
"""

from __future__ import annotations

import io
import math

import numpy as np

from cranksynth.plotting import (
    design_label,
    plot_branch,
    plot_campbell,
    plot_orbit,
    plot_tongue,
    plt,
    rpm_axis,
)

DPI = 110
KIND_COLOR = {"LP": "tab:red", "PD": "tab:purple", "NS": "tab:green", "BP": "tab:gray"}
#: The dissertation's printed equation in the figure beside the rod (a light orange band).
PRINTED_COLOR = "#f7b56e"


def png_bytes(fig) -> bytes:
    """The figure as PNG bytes (and close it)."""
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=DPI)
    plt.close(fig)
    return buf.getvalue()


def _rpm_axis(ax, data: dict) -> None:
    """A secondary top axis in rpm, when the study has SI scales."""
    sc = (data.get("design") or {}).get("scales")
    if not sc:
        return
    rpm_axis(ax, sc["rpm_at_omega_1"])


def _vline_labels(ax, xs, labels, color="0.6") -> None:
    for x, lab in zip(xs, labels, strict=True):
        ax.axvline(x, color=color, lw=0.6, ls=":")
        ax.annotate(lab, (x, 1.0), xycoords=("data", "axes fraction"), xytext=(2, -10),
                    textcoords="offset points", fontsize=7, color="0.4")


def fig_response(data: dict, objects: dict):
    """Period-1 response, period-2 branches, special points; rpm on top."""
    br = objects.get("branch")
    if br is None:
        return None
    pdl = objects.get("pd_branches") or []
    fig, ax = plt.subplots(figsize=(7.6, 4.6))
    labels = [design_label(br.design)] + [f"period-2 from {pd.label}" for pd, _ in pdl]
    plot_branch([br] + [b for _, b in pdl], ax=ax, label=labels)
    ax.set_xlim(*data["response"]["omega_range"])
    ax.set_yscale("symlog", linthresh=1e-3)
    top = max(float(np.max(b.amplitude)) for b in [br] + [b for _, b in pdl])
    ax.set_ylim(0.0, 1.6 * top)          # room above the highest branch for its labels
    ax.set_ylabel("amplitude max |v| = max |v_mid| / L")
    bound = (data.get("design") or {}).get("validity")
    if bound and top > bound:
        _validity_line(ax, data)
    _rpm_axis(ax, data)
    ax.grid(alpha=0.25, lw=0.5)
    fig.tight_layout()
    return fig


def _validity_line(ax, data: dict) -> None:
    """The model's validity bound of the deflection, with the region above it shaded."""
    bound = (data.get("design") or {}).get("validity")
    if not bound:
        return
    top = ax.get_ylim()[1]
    ax.axhline(bound, color="0.35", lw=0.8, ls=":", zorder=1)
    if top > bound:
        ax.axhspan(bound, top, color="0.5", alpha=0.08, lw=0, zorder=0)
        ax.set_ylim(top=top)
    ax.annotate(f"beyond the model (max |v| / L > {bound:g})", (0.01, bound),
                xycoords=("axes fraction", "data"), xytext=(0, 3), textcoords="offset points", fontsize=7,
                color="0.35")


def _staggered_labels(ax, points: list[tuple[float, float, str, str]], span: float) -> None:
    """Labels of special points; of two or more closer than 4 % of the axis span (LP1 and LP2
    of a narrow fold region) the first goes left of its marker, the others right and higher."""
    pts = sorted(points)
    for i, (x, y, label, color) in enumerate(pts):
        k = 0
        while i - k - 1 >= 0 and abs(pts[i - k - 1][0] - x) < 0.04 * span:
            k += 1
        near_next = i + 1 < len(pts) and abs(pts[i + 1][0] - x) < 0.04 * span
        left = k == 0 and near_next
        ax.annotate(label, (x, y), xytext=(-4 if left else 4, 5 + 8 * k), textcoords="offset points",
                    fontsize=7, color=color, ha="right" if left else "left")


def fig_stability(data: dict, objects: dict):
    """Largest Floquet multiplier modulus along the branches; unstable bands between the located
    special points shaded; the period-2 curves clipped at the top of the axis."""
    r = data.get("response")
    if not r:
        return None
    fig, ax = plt.subplots(figsize=(7.6, 3.6))
    w = np.array(r["omega"], float)
    rho = np.array(r["spectral_radius"], float)
    ax.plot(w, rho, color="tab:blue", lw=1.2, label="period-1 response")
    top = max(1.3, 1.05 * float(np.nanmax(rho))) if rho.size else 1.3
    top = min(top, 3.0)
    for b in (data.get("pd_branches") or {}).get("branches", []):
        rb = np.array(b["spectral_radius"], float)
        over = bool(rb.size and np.nanmax(rb) > top)
        ax.plot(np.array(b["omega"], float), np.minimum(rb, top), lw=1.0, ls="-.", color="tab:orange",
                label=f"period-2 from {b['from']}" + (f" (clipped at {top:.2g})" if over else ""))
    ax.axhline(1.0, color="k", lw=0.7)
    first = True
    for band in r.get("unstable_intervals", []):
        ax.axvspan(band["from"]["omega"], band["to"]["omega"], color="tab:red", alpha=0.12, lw=0,
                   label="period-1 unstable" if first else "_nolegend_")
        first = False
    pts = []
    for sp in r["special_points"]:
        ax.plot([sp["omega"]], [1.0], "o", mfc="white", mec=KIND_COLOR.get(sp["kind"], "k"), ms=5)
        pts.append((sp["omega"], 1.0, sp["label"], "k"))
    lo, hi = r["omega_range"]
    _staggered_labels(ax, pts, hi - lo)
    ax.set_xlim(lo, hi)
    ax.set_ylim(0.0, top)
    ax.set_xlabel("frequency ratio Omega")
    ax.set_ylabel("max |Floquet multiplier|")
    return _finish(fig, ax, data, "lower right")


def _finish(fig, ax, data: dict, legend: str):
    """A figure's common end: the legend at ``legend``, rpm on top (SI rod), a light grid."""
    ax.legend(fontsize=7, frameon=False, loc=legend)
    _rpm_axis(ax, data)
    ax.grid(alpha=0.25, lw=0.5)
    fig.tight_layout()
    return fig


def fig_operating(data: dict, objects: dict):
    orb = objects.get("operating_orbit")
    if orb is None:
        return None
    return plot_orbit(orb)


def fig_tongue(data: dict, objects: dict):
    """PD curve in (Omega, parameter): the principal instability tongue."""
    t = data.get("tongue")
    if not t or not t.get("available"):
        return None
    sc = (data.get("design") or {}).get("scales")
    return plot_tongue(data, sc["rpm_at_omega_1"] if sc else None)


def fig_superharmonic(data: dict, objects: dict):
    """2nd harmonic at Omega = 1/2 and 3rd at 1/3 against S."""
    s = data.get("superharmonic")
    if not s or "curves" not in s:
        return None
    curves = s["curves"]
    fig, axes = plt.subplots(1, len(curves), figsize=(3.9 * len(curves), 3.6), squeeze=False)
    S = np.array(s["S"], float)
    mms = data.get("mms") or {}
    sup = {d["order"]: d["S"] for d in mms.get("suppressing_S", [])}
    opt = data.get("optimization") if isinstance(data.get("optimization"), dict) else None
    for ax, c in zip(axes[0], curves, strict=True):
        k = c["order"]
        # a coarse grid (the distributed rod's few values of S) shows its points, not a curve
        ax.semilogy(S, np.maximum(np.array(c["amplitude"], float), 1e-16), color="tab:blue", lw=1.3,
                    marker="o" if len(S) <= 12 else None, ms=3, label="numerics (collocation)")
        ax.axvline(s["design_S"], color="k", ls="--", lw=0.8)
        ax.plot([s["design_S"]], [c["at_design"]], "o", color="k", ms=5,
                label=f"this design, S = {s['design_S']:.3g}")
        for v in sup.get(k, []):
            if v is not None and S.min() <= v <= S.max():
                ax.axvline(v, color="tab:orange", lw=1.0, ls="-.", label="MMS: suppressing S")
        if opt and opt.get("design") and opt.get("success"):
            so = opt["design"]["S"]
            if S.min() <= so <= S.max():
                ax.axvline(so, color="tab:green", lw=1.0, label=f"optimized S = {so:.3g}")
        ax.set_xlabel("mass ratio S")
        ax.set_ylabel(f"2|c_{k}| at Omega = 1/{k}")
        nth = {2: "2nd", 3: "3rd"}.get(k, f"{k}th")
        ax.set_title(f"{nth} harmonic at Omega = 1/{k}", fontsize=9)
        ax.grid(alpha=0.25, lw=0.5, which="both")
        handles, labels = ax.get_legend_handles_labels()
        uniq = dict(zip(labels, handles, strict=True))
        ax.legend(uniq.values(), uniq.keys(), fontsize=7, frameon=False)
    fig.tight_layout()
    return fig


def fig_harmonics(data: dict, objects: dict):
    """Harmonic amplitudes 2|c_k| along the response below the primary resonance."""
    h = data.get("harmonics")
    if not h or "amplitude" not in h:
        return None
    fig, ax = plt.subplots(figsize=(7.6, 4.0))
    w = np.array(h["omega"], float)
    for k, a in enumerate(h["amplitude"], start=1):
        ax.semilogy(w, np.maximum(np.array(a, float), 1e-18), lw=1.1, label=f"k = {k}")
    ks = [k for k in range(2, h["kmax"] + 1) if w.min() <= 1.0 / k <= w.max()]
    _vline_labels(ax, [1.0 / k for k in ks], [f"1/{k}" for k in ks])
    for p in h["superharmonic_peaks"]:
        ax.plot([p["omega"]], [p["amplitude"]], "o", mfc="white", mec="k", ms=5)
    ax.set_xlabel("frequency ratio Omega")
    ax.set_ylabel("harmonic amplitude 2|c_k|")
    ax.set_xlim(w.min(), w.max())
    ax.legend(fontsize=7, frameon=False, ncol=4, loc="lower right")
    _rpm_axis(ax, data)
    ax.grid(alpha=0.25, lw=0.5, which="both")
    fig.tight_layout()
    return fig


#: Colour of an MMS curve by the harmonic its amplitude belongs to.
HARMONIC_COLOR = {1.0: "tab:orange", 2.0: "tab:green", 3.0: "tab:red", 0.5: "tab:purple",
                  1.0 / 3.0: "tab:olive"}


def _harmonic_name(h) -> str:
    if h is None:
        return "MMS"
    h = float(h)
    for k in (2, 3):
        if abs(h - 1.0 / k) < 1e-9:
            return f"harmonic Omega/{k}"
    return "harmonic Omega" if abs(h - 1.0) < 1e-9 else f"harmonic {h:g} Omega"


def fig_mms(data: dict, objects: dict):
    """Special points and curves of the MMS beside the numerics: one colour and one legend
    entry per harmonic, the MMS's unstable parts dashed."""
    m = data.get("mms")
    br = objects.get("branch")
    if not m or not m.get("available") or br is None:
        return None
    fig, ax = plt.subplots(figsize=(7.6, 4.4))
    # a wide translucent band, so the MMS curves drawn thin on top leave it visible where they agree
    plot_branch(br, ax=ax, label="numerics: max |v| (collocation + continuation)", color="#1f77b466", lw=4.0)
    seen = set()
    for c in m.get("curves", []):
        h = c.get("harmonic")
        color = HARMONIC_COLOR.get(min(HARMONIC_COLOR, key=lambda k: abs(k - h)) if h is not None else 1.0)
        name = f"MMS, {_harmonic_name(h)}"
        w, a = np.array(c["omega"], float), np.array(c["amplitude"], float)
        st = np.array(c.get("stable") or [True] * len(w), bool)
        for stable in (True, False):
            y = np.where(st == stable, a, np.nan)
            if np.all(np.isnan(y)):
                continue
            # thin and above the numerics' thick line, so both stay visible where they agree
            ax.plot(w, y, color=color, lw=0.9, ls="-" if stable else "--", zorder=3,
                    label=name if name not in seen else "_nolegend_")
            seen.add(name)
    first = True
    for p in m["special_points"]:
        w = p.get("window")
        # a point outside its formula's validity window is no prediction of the rod
        if p.get("omega") is None or (w is not None and not w[0] <= p["omega"] <= w[1]):
            continue
        y = p.get("amplitude")
        if y is None or not math.isfinite(y):
            ax.axvline(p["omega"], color="0.4", lw=0.8, ls=":",
                       label="MMS special point" if first else "_nolegend_")
        else:
            ax.plot([p["omega"]], [y], "x", color="k", ms=7, mew=1.5,
                    label="MMS special point" if first else "_nolegend_")
        first = False
    ax.set_xlim(*data["response"]["omega_range"])
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_ylim(0.0, 1.6 * float(np.max(br.amplitude)))    # room for the labels above the peak
    ax.legend(fontsize=7, frameon=False)
    _rpm_axis(ax, data)
    ax.grid(alpha=0.25, lw=0.5)
    fig.tight_layout()
    return fig


def fig_optimization(data: dict, objects: dict):
    """Iteration history, and the response before and after."""
    o = data.get("optimization")
    if not isinstance(o, dict) or "history" not in o:
        return None
    after = objects.get("response_after")
    br = objects.get("branch")
    ncol = 2 if (after is not None and br is not None) else 1
    fig, axes = plt.subplots(1, ncol, figsize=(5.2 * ncol, 3.8), squeeze=False)
    ax = axes[0][0]
    it = [h.get("iteration", i) for i, h in enumerate(o["history"])]
    f = [h.get("objective") for h in o["history"]]
    ax.plot(it, f, "o-", color="tab:blue", ms=4, label="objective")
    ax.set_xlabel("SCP iteration" if o["method"] != "nlp" else "iteration")
    ax.set_ylabel(o.get("objective_type", "objective"))
    ax.grid(alpha=0.25, lw=0.5)
    viol = [h.get("max_violation") or 0.0 for h in o["history"]]
    if any(v > 0 for v in viol):
        ax2 = ax.twinx()
        ax2.semilogy(it, np.maximum(viol, 1e-16), "s--", color="tab:red", ms=3, lw=0.8)
        ax2.set_ylabel("max normalized violation", color="tab:red", fontsize=8)
    ax.set_title("optimization history", fontsize=9)
    if ncol == 2:
        ax = axes[0][1]
        plot_branch(after, ax=ax, label="after: " + design_label(after.design), color="tab:green", lw=2.4)
        plot_branch(br, ax=ax, label="before: " + design_label(br.design), color="0.25", lw=1.0)
        near = (data.get("instability") or {}).get("near", 2.0)
        ax.set_xlim(0.75 * near, 1.25 * near)
        amp = np.r_[np.asarray(br.amplitude)[(br.omega > 0.75 * near) & (br.omega < 1.25 * near)],
                    np.asarray(after.amplitude)[(after.omega > 0.75 * near) & (after.omega < 1.25 * near)]]
        if amp.size:
            ax.set_ylim(0.0, 1.2 * float(amp.max()))
        ax.set_title("response near the parametric resonance", fontsize=9)
        ax.grid(alpha=0.25, lw=0.5)
    fig.tight_layout()
    return fig


def fig_certificate(data: dict, objects: dict):
    """Spectral radius over the certified band, with the certified bounds."""
    o = data.get("optimization")
    c = o.get("certificate") if isinstance(o, dict) else None
    if not c or not c.get("branch_omega"):
        return None
    fig, ax = plt.subplots(figsize=(7.6, 3.4))
    ax.plot(c["branch_omega"], c["branch_spectral_radius"], color="tab:blue", lw=1.2,
            label="max |multiplier| along the continued branch")
    if c["sample_omega"] and c["rho"]:
        ax.plot(c["sample_omega"], c["rho"], "v", color="tab:green" if c["certified"] else "tab:red", ms=6,
                label="bound rho_i from a Lyapunov matrix P_i ("
                      + ("band certified" if c["certified"] else "band NOT certified") + ")")
    if c.get("rho_max") is not None:
        ax.axhline(c["rho_max"], color="tab:red", lw=0.9, ls="--",
                   label=f"required rho_max = {c['rho_max']:g}")
    ax.axhline(1.0, color="k", lw=0.6)
    if c.get("operating_omega") is not None:
        ax.axvline(c["operating_omega"], color="k", lw=0.9, ls="-.",
                   label="operating speed" + ("" if c.get("operating_inside") else " (outside the band)"))
    ax.set_ylim(0.0, 1.1)
    ax.set_xlabel("frequency ratio Omega")
    ax.set_ylabel("spectral radius")
    ax.legend(fontsize=7, frameon=False, loc="lower right")
    _rpm_axis(ax, data)
    ax.grid(alpha=0.25, lw=0.5)
    fig.tight_layout()
    return fig


def fig_comparison(data: dict, objects: dict):
    """The start design's response beside the optimum's over the problem's band."""
    start, opt = objects.get("response_start"), objects.get("branch")
    if start is None or opt is None:
        return None
    fig, ax = plt.subplots(figsize=(7.6, 4.0))
    plot_branch(start, ax=ax, label="start: " + design_label(start.design), color="0.45", lw=1.0)
    plot_branch(opt, ax=ax, label="optimum: " + design_label(opt.design), color="tab:green", lw=2.0)
    ax.set_xlim(*data["comparison"]["omega_range"])
    ax.set_ylabel("amplitude max |v|")
    _rpm_axis(ax, data)
    ax.grid(alpha=0.25, lw=0.5)
    fig.tight_layout()
    return fig


def fig_dissertation(data: dict, objects: dict):
    """The rod's response beside the dissertation's printed equation (4.21) over the studied
    range, the operating speed marked."""
    rod, printed = objects.get("branch"), objects.get("dissertation_branch")
    d = data.get("dissertation") or {}
    if rod is None or printed is None or not d.get("available"):
        return None
    fig, ax = plt.subplots(figsize=(7.6, 4.2))
    n = d["rod"]["modes"]
    # the printed form first, as a wide light band: where the two responses agree (far from
    # the resonances) the rod's thin line runs inside it instead of hiding under it; its
    # points unlabelled, beside the rod's they would overprint them (the table pairs them)
    plot_branch(printed, ax=ax, label="eq. (4.21) as printed, same S, xi, damping", color=PRINTED_COLOR,
                lw=3.2, annotate=False)
    plot_branch(rod, ax=ax, label=f"the rod: {d['rod']['name']} ({n} mode{'s' if n != 1 else ''})",
                color="tab:blue", lw=1.2)
    ax.set_xlim(*d["response"]["omega_range"])
    top = max(float(np.max(rod.amplitude)), float(np.max(printed.amplitude)))
    ax.set_ylim(0.0, 1.25 * top)
    ax.axvline(d["operating"]["omega"], color="0.3", lw=0.8, ls=":")
    ax.set_ylabel("amplitude max |v| = max |v_mid| / L")
    return _finish(fig, ax, data, "upper right")


#: name -> function, in report order.
def fig_campbell(data: dict, objects: dict):
    m = data.get("modal") or {}
    if "campbell" not in m:
        return None
    sc = (data.get("design") or {}).get("scales")
    fig = plot_campbell(m["campbell"], rpm=sc["rpm_at_omega_1"] if sc else None, modelled=m["model_modes"])
    op = m.get("operating_omega")
    if op is not None:
        ax = fig.axes[0]
        ax.axvline(op, color="k", lw=0.8, ls=":")
        ax.annotate("operating", (op, ax.get_ylim()[1]), fontsize=7, xytext=(3, -10),
                    textcoords="offset points")
    return fig


STUDY_FIGURES = {
    "comparison": fig_comparison,
    "response": fig_response,
    "stability": fig_stability,
    "operating": fig_operating,
    "tongue": fig_tongue,
    "superharmonic": fig_superharmonic,
    "harmonics": fig_harmonics,
    "campbell": fig_campbell,
    "dissertation": fig_dissertation,
    "mms": fig_mms,
    "optimization": fig_optimization,
    "certificate": fig_certificate,
}
