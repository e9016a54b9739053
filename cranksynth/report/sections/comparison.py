"""The start design against the optimum.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, table
from cranksynth.report.sections.common import failed, fig, si_on, speed


def section_comparison(r: Renderer, figs: dict) -> str:
    if not r.has("comparison.optimum"):
        return failed(r, "comparison")
    si = si_on(r)
    c = "comparison"

    def both(key: str, fmt: str, unit: str = "") -> list[str]:
        return [
            r.num(f"{c}.start.{key}", fmt, unit) if r.has(f"{c}.start.{key}") else "&ndash;",
            r.num(f"{c}.optimum.{key}", fmt, unit) if r.has(f"{c}.optimum.{key}") else "&ndash;",
        ]

    rows = [
        ["S", *both("design.S", ".5g")],
        ["xi", *both("design.xi", ".5g")],
        ["mu2", *both("design.mu2", ".5g")],
    ]
    if si:
        rows += [
            ["slider mass", *both("si.m_slider_g", ".4g", "g")],
            ["crank radius", *both("si.r_mm", ".4g", "mm")],
            ["Kelvin-Voigt damping mu_c", *both("si.mu_c", ".4g", "Pa s")],
        ]
    rows += [
        [
            "largest amplitude in the band",
            *both("peak_amplitude_mm" if si else "peak_amplitude", ".4g", "mm" if si else ""),
        ],
        ["largest |multiplier| in the band", *both("max_spectral_radius", ".5f")],
        [
            "response at the operating speed",
            *both("operating.amplitude_mm" if si else "operating.amplitude", ".4g", "mm" if si else ""),
        ],
        [
            "stable at the operating speed",
            r.flag(f"{c}.start.operating.stable"),
            r.flag(f"{c}.optimum.operating.stable"),
        ],
    ]
    if r.has(f"{c}.optimum.operating.stress"):
        rows.append(
            ["bending stress at the operating speed", *both("operating.stress.bending_mpa", ".4g", "MPa")]
        )
    pts = []
    for side in ("start", "optimum"):
        sps = r.get(f"{c}.{side}.special_points") or []
        pts.append(
            ", ".join(
                f"{r.text(f'{c}.{side}.special_points.{i}.label')} "
                f"{speed(r, f'{c}.{side}.special_points.{i}.omega', f'{c}.{side}.special_points.{i}.rpm')}"
                for i, _ in enumerate(sps)
            )
            or "none"
        )
    rows.append(["special points in the band", *pts])
    band = f"Omega {r.num(c + '.omega_range.0', '.4g')} to {r.num(c + '.omega_range.1', '.4g')}"
    if si:
        band += f" ({r.num(c + '.rpm_range.0', '.0f')} to {r.num(c + '.rpm_range.1', '.0f')} rpm)"
    return (
        f"<p>The start design of the problem and the optimum, side by side, over the problem's speed band "
        f"{band}. Everything else on this page is about the optimum.</p>"
        + table(["", "start", "optimum"], rows, {1, 2})
        + fig(
            r,
            figs,
            "comparison",
            "<b>Start and optimum.</b> The frequency responses of the start design "
            "(grey) and of the optimum (green) over the problem's band.",
            "start and optimum",
        )
    )
