"""The operating speed: the periodic response there, its multipliers and stresses.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import flag, has, num, table, text, val
from cranksynth.report.data import ReportData, Stress
from cranksynth.report.sections.common import beyond, failed, fig, mults, si_on, warnings_of


def _revolutions(k: int) -> str:
    """The orbit's period in words: one crank revolution, or k of them (a four-stroke slider
    force's orbit, a period-k response)."""
    return "one crank revolution" if int(k) == 1 else f"{int(k)} crank revolutions (the orbit's period)"


def _stress_rows(s: Stress) -> list[list[str]]:
    rows = [
        ["bending stress (outer fibre, peak)", num(s.bending_mpa, ".4g", "MPa")],
        [
            "axial stress, tension / compression",
            f"{num(s.axial_tension_mpa, '.3g')} / {num(s.axial_compression_mpa, '.3g')} MPa",
        ],
        ["combined stress", num(s.combined_mpa, ".4g", "MPa")],
        ["safety factor",
         num(s.safety_factor, ".3g") if has(s.safety_factor) else "no allowable stress given"],
        [
            "largest compressive force / Euler load",
            f"{num(s.compression_force, '.4g')} N / {num(s.euler_load, '.4g')} N",
        ],
    ]
    if has(s.buckling_ratio):
        # a slider force: the peaks' crank angles and the buckling ratio under gas plus inertia load
        rows += [
            ["largest slider force", f"{num(s.gas_force_max, '.4g', 'N')} at "
             f"{num(s.gas_force_crank_deg, '.1f', 'deg')}"],
            ["crank angle of the bending / combined / compression peak",
             f"{num(s.bending_crank_deg, '.1f')} / {num(s.combined_crank_deg, '.1f')} / "
             f"{num(s.compression_crank_deg, '.1f')} deg"],
            ["static buckling load (with shear)", num(s.buckling_load, ".4g", "N")],
            ["buckling ratio (gas + inertia load)", num(s.buckling_ratio, ".3g")],
        ]
    return rows


def section_operating(d: ReportData, figs: dict) -> str:
    o = d.operating
    if not has(o.omega):
        return failed(o)
    si = si_on(d)
    beyond_text = f'<div class="fail">{text(o.validity_reason)}.</div>' if has(o.validity_reason) else ""
    rows = [
        ["crank speed", num(o.rpm, ".6g", "rpm") if si else "&ndash;"],
        ["frequency ratio Omega", num(o.omega, ".6g")],
        ["amplitude max |v|", num(o.amplitude, ".6g") + beyond(o.beyond_validity)],
    ]
    if si:
        rows.append(["mid-span deflection amplitude", num(o.amplitude_mm, ".4g", "mm")])
    rows += [
        ["stable", flag(o.stable)],
        ["largest |multiplier|", num(o.spectral_radius, ".6f")],
        ["Floquet multipliers", mults(o.multipliers)],
    ]
    if o.stress is not None:
        rows += _stress_rows(o.stress)
    hrows = []
    for h in o.harmonics or ():
        hrows.append(
            # the crank order n / k of harmonic n (half orders on a four-stroke force's 2T orbit)
            [num(h.crank_order, "g"), num(h.amplitude, ".4e")]
            + ([num(h.amplitude_mm, ".4g")] if si else [])
        )
    out = [
        beyond_text,
        warnings_of(o),
        '<div class="grid2"><div>',
        table(["quantity", "value"], rows, {1}),
        "</div><div>",
        table(["crank order", "2|c|"] + (["[mm]"] if si else []), hrows, {0, 1, 2}),
        "</div></div>",
    ]
    cap = (
        f"<b>Periodic response at the operating speed</b> Omega = {num(o.omega, '.5g')}"
        + (f" ({num(o.rpm, '.0f')} rpm)" if si else "")
        + f": v(t) over {_revolutions(val(o.k) or 1)} (left) and the Floquet multipliers "
        "with the unit circle (right)."
    )
    out.append(fig(figs, "operating", cap, "orbit at the operating speed"))
    return "".join(out)
