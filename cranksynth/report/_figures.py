"""The report's figures (matplotlib, Agg).

Each figure function takes the study's ``data`` dict and ``objects`` (see
:class:`cranksynth.study.StudyResult`) and returns a Figure, or None when
its section has nothing to draw.  The curves of the frequency responses are
drawn with :func:`cranksynth.plotting.plot_branch`; everything else is
drawn from the numbers in ``data`` (which are written to data.json).
"""

from __future__ import annotations

import importlib
import io
import math

import numpy as np

from .. import plotting  # noqa: F401  (selects the Agg backend before pyplot is imported)
from ..plotting import design_label, plot_branch, plot_orbit, plot_tongue, rpm_axis

plt = getattr(plotting, "plt", None) or importlib.import_module("matplotlib.pyplot")

DPI = 110
KIND_COLOR = {"LP": "tab:red", "PD": "tab:purple", "NS": "tab:green", "BP": "tab:gray"}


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
    ax.set_ylim(0.0, None)
    ax.set_ylabel("amplitude max |v| = max |v_mid| / L")
    _rpm_axis(ax, data)
    ax.grid(alpha=0.25, lw=0.5)
    fig.tight_layout()
    return fig


def fig_stability(data: dict, objects: dict):
    """Largest Floquet multiplier modulus along the branches."""
    r = data.get("response")
    if not r:
        return None
    fig, ax = plt.subplots(figsize=(7.6, 3.4))
    w = np.array(r["omega"], float)
    rho = np.array(r["spectral_radius"], float)
    ax.plot(w, rho, color="tab:blue", lw=1.2, label="period-1 response")
    for b in (data.get("pd_branches") or {}).get("branches", []):
        ax.plot(np.array(b["omega"], float), np.array(b["spectral_radius"], float), lw=1.0, ls="-.",
                label=f"period-2 from {b['from']}")
    ax.axhline(1.0, color="k", lw=0.7)
    st = np.array(r["stable"], bool)
    ax.fill_between(w, 0, 1, where=~st, color="tab:red", alpha=0.12, step="mid",
                    transform=ax.get_xaxis_transform(), label="period-1 unstable")
    for sp in r["special_points"]:
        ax.plot([sp["omega"]], [1.0], "o", mfc="white", mec=KIND_COLOR.get(sp["kind"], "k"), ms=5)
        ax.annotate(sp["label"], (sp["omega"], 1.0), xytext=(3, 5), textcoords="offset points", fontsize=7)
    ax.set_xlim(*r["omega_range"])
    ax.set_ylim(0.0, max(1.3, float(np.nanmax(rho)) * 1.05 if rho.size else 1.3))
    ax.set_xlabel("frequency ratio Omega")
    ax.set_ylabel("max |Floquet multiplier|")
    ax.legend(fontsize=7, frameon=False, loc="lower right")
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
    fig = plot_tongue(data)
    _rpm_axis(fig.axes[0], data)
    return fig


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
        ax.semilogy(S, np.maximum(np.array(c["amplitude"], float), 1e-16), color="tab:blue", lw=1.3,
                    label="numerics (collocation)")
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


def fig_mms(data: dict, objects: dict):
    """Special points (and curves, if offered) of the MMS beside the numerics."""
    m = data.get("mms")
    br = objects.get("branch")
    if not m or not m.get("available") or br is None:
        return None
    fig, ax = plt.subplots(figsize=(7.6, 4.4))
    plot_branch(br, ax=ax, label="numerics (collocation + continuation)", color="tab:blue")
    for c in m.get("curves", []):
        ax.plot(c["omega"], c["amplitude"], color="tab:orange", lw=1.0, alpha=0.9, label=c["label"])
    first = True
    for p in m["special_points"]:
        if p.get("omega") is None:
            continue
        y = p.get("amplitude")
        if y is None or not math.isfinite(y):
            ax.axvline(p["omega"], color="tab:orange", lw=0.8, ls=":",
                       label="MMS special point" if first else "_nolegend_")
        else:
            ax.plot([p["omega"]], [y], "x", color="tab:orange", ms=7, mew=1.5,
                    label="MMS special point" if first else "_nolegend_")
        first = False
    ax.set_xlim(*data["response"]["omega_range"])
    ax.set_yscale("symlog", linthresh=1e-3)
    ax.set_ylim(0.0, None)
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
    ax.set_ylim(0.0, 1.1)
    ax.set_xlabel("frequency ratio Omega")
    ax.set_ylabel("spectral radius")
    ax.legend(fontsize=7, frameon=False, loc="lower right")
    _rpm_axis(ax, data)
    ax.grid(alpha=0.25, lw=0.5)
    fig.tight_layout()
    return fig


#: name -> function, in report order.
STUDY_FIGURES = {
    "response": fig_response,
    "stability": fig_stability,
    "operating": fig_operating,
    "tongue": fig_tongue,
    "superharmonic": fig_superharmonic,
    "harmonics": fig_harmonics,
    "mms": fig_mms,
    "optimization": fig_optimization,
    "certificate": fig_certificate,
}
