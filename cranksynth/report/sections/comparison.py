"""The start design against the optimum.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from collections.abc import Callable

from cranksynth.report._html import flag, has, num, table, text
from cranksynth.report.data import ComparisonSide, Num, ReportData
from cranksynth.report.sections.common import failed, fig, si_on, speed


def _design(name: str) -> Callable[[ComparisonSide], Num | None]:
    return lambda side: side.design and getattr(side.design, name)


def _si(name: str) -> Callable[[ComparisonSide], Num | None]:
    return lambda side: side.si and getattr(side.si, name)


def _operating(name: str) -> Callable[[ComparisonSide], Num | None]:
    return lambda side: side.operating and getattr(side.operating, name)


def section_comparison(d: ReportData, figs: dict) -> str:
    c = d.comparison
    if c.optimum is None:
        return failed(c)
    si = si_on(d)
    sides = (c.start, c.optimum)

    def both(pick: Callable[[ComparisonSide], Num | None], fmt: str, unit: str = "") -> list[str]:
        """The quantity ``pick`` of the start and the optimum (a dash where a side lacks it)."""
        out = []
        for side in sides:
            x = pick(side) if side is not None else None
            out.append(num(x, fmt, unit) if has(x) else "&ndash;")
        return out

    rows = [
        ["S", *both(_design("S"), ".5g")],
        ["xi", *both(_design("xi"), ".5g")],
        ["mu2", *both(_design("mu2"), ".5g")],
    ]
    if si:
        rows += [
            ["slider mass", *both(_si("m_slider_g"), ".4g", "g")],
            ["crank radius", *both(_si("r_mm"), ".4g", "mm")],
            ["Kelvin-Voigt damping mu_c", *both(_si("mu_c"), ".4g", "Pa s")],
        ]
    rows += [
        [
            "largest amplitude in the band",
            *both((lambda s: s.peak_amplitude_mm) if si else (lambda s: s.peak_amplitude), ".4g",
                  "mm" if si else ""),
        ],
        ["largest |multiplier| in the band", *both(lambda s: s.max_spectral_radius, ".5f")],
        [
            "response at the operating speed",
            *both(_operating("amplitude_mm" if si else "amplitude"), ".4g", "mm" if si else ""),
        ],
        [
            "stable at the operating speed",
            flag(c.start.operating.stable),
            flag(c.optimum.operating.stable),
        ],
    ]
    if c.optimum.operating is not None and c.optimum.operating.stress is not None:
        rows.append(
            ["bending stress at the operating speed",
             *both(lambda s: s.operating and s.operating.stress and s.operating.stress.bending_mpa, ".4g",
                   "MPa")]
        )
    pts = []
    for side in sides:
        pts.append(
            ", ".join(f"{text(p.label)} {speed(d, p.omega, p.rpm)}" for p in side.special_points or ())
            or "none"
        )
    rows.append(["special points in the band", *pts])
    band = f"Omega {num(c.omega_range[0], '.4g')} to {num(c.omega_range[1], '.4g')}"
    if si:
        band += f" ({num(c.rpm_range[0], '.0f')} to {num(c.rpm_range[1], '.0f')} rpm)"
    return (
        f"<p>The start design of the problem and the optimum, side by side, over the problem's speed band "
        f"{band}. Everything else on this page is about the optimum.</p>"
        + table(["", "start", "optimum"], rows, {1, 2})
        + fig(
            figs,
            "comparison",
            "<b>Start and optimum.</b> The frequency responses of the start design "
            "(grey) and of the optimum (green) over the problem's band.",
            "start and optimum",
        )
    )
