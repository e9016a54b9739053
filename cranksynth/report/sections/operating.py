"""The operating speed: the periodic response there, its multipliers and stresses.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, table
from cranksynth.report.sections.common import beyond, failed, fig, mults, si_on, warnings_of


def _revolutions(k: int) -> str:
    """The orbit's period in words: one crank revolution, or k of them (a four-stroke slider
    force's orbit, a period-k response)."""
    return "one crank revolution" if int(k) == 1 else f"{int(k)} crank revolutions (the orbit's period)"


def section_operating(r: Renderer, figs: dict) -> str:
    if not r.has("operating.omega"):
        return failed(r, "operating")
    si = si_on(r)
    beyond_text = (f'<div class="fail">{r.text("operating.validity_reason")}.</div>'
                   if r.has("operating.validity_reason") else "")
    rows = [
        ["crank speed", r.num("operating.rpm", ".6g", "rpm") if si else "&ndash;"],
        ["frequency ratio Omega", r.num("operating.omega", ".6g")],
        ["amplitude max |v|", r.num("operating.amplitude", ".6g") + beyond(r, "operating.beyond_validity")],
    ]
    if si:
        rows.append(["mid-span deflection amplitude", r.num("operating.amplitude_mm", ".4g", "mm")])
    rows += [
        ["stable", r.flag("operating.stable")],
        ["largest |multiplier|", r.num("operating.spectral_radius", ".6f")],
        ["Floquet multipliers", mults(r, "operating.multipliers")],
    ]
    if r.has("operating.stress"):
        k = "operating.stress"
        rows += [
            ["bending stress (outer fibre, peak)", r.num(f"{k}.bending_mpa", ".4g", "MPa")],
            [
                "axial stress, tension / compression",
                f"{r.num(f'{k}.axial_tension_mpa', '.3g')} / "
                f"{r.num(f'{k}.axial_compression_mpa', '.3g')} MPa",
            ],
            ["combined stress", r.num(f"{k}.combined_mpa", ".4g", "MPa")],
            [
                "safety factor",
                r.num(f"{k}.safety_factor", ".3g")
                if r.has(f"{k}.safety_factor")
                else "no allowable stress given",
            ],
            [
                "largest compressive force / Euler load",
                f"{r.num(f'{k}.compression_force', '.4g')} N / {r.num(f'{k}.euler_load', '.4g')} N",
            ],
        ]
        if r.has(f"{k}.buckling_ratio"):
            # a slider force: the peaks' crank angles and the buckling ratio under gas plus inertia load
            rows += [
                ["largest slider force", f"{r.num(f'{k}.gas_force_max', '.4g', 'N')} at "
                 f"{r.num(f'{k}.gas_force_crank_deg', '.1f', 'deg')}"],
                ["crank angle of the bending / combined / compression peak",
                 f"{r.num(f'{k}.bending_crank_deg', '.1f')} / {r.num(f'{k}.combined_crank_deg', '.1f')} / "
                 f"{r.num(f'{k}.compression_crank_deg', '.1f')} deg"],
                ["static buckling load (with shear)", r.num(f"{k}.buckling_load", ".4g", "N")],
                ["buckling ratio (gas + inertia load)", r.num(f"{k}.buckling_ratio", ".3g")],
            ]
    hrows = []
    for i, _ in enumerate(r.get("operating.harmonics") or []):
        k = f"operating.harmonics.{i}"
        hrows.append(
            # the crank order n / k of harmonic n (half orders on a four-stroke force's 2T orbit)
            [r.num(f"{k}.crank_order", "g"), r.num(f"{k}.amplitude", ".4e")]
            + ([r.num(f"{k}.amplitude_mm", ".4g")] if si else [])
        )
    out = [
        beyond_text,
        warnings_of(r, "operating"),
        '<div class="grid2"><div>',
        table(["quantity", "value"], rows, {1}),
        "</div><div>",
        table(["crank order", "2|c|"] + (["[mm]"] if si else []), hrows, {0, 1, 2}),
        "</div></div>",
    ]
    cap = (
        f"<b>Periodic response at the operating speed</b> Omega = {r.num('operating.omega', '.5g')}"
        + (f" ({r.num('operating.rpm', '.0f')} rpm)" if si else "")
        + f": v(t) over {_revolutions(r.get('operating.k') or 1)} (left) and the Floquet multipliers "
        "with the unit circle (right)."
    )
    out.append(fig(r, figs, "operating", cap, "orbit at the operating speed"))
    return "".join(out)
