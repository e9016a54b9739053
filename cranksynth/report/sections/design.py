"""The design: the rod's parameters and, for an SI rod, its dimensions and hardware.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import esc, has, num, table, text, val
from cranksynth.report.data import SI, Dimensionless, ReportData, Scales
from cranksynth.report.sections.common import hardware, si_on


def section_design(d: ReportData, figs: dict | None = None) -> str:
    si = si_on(d)
    g = d.design
    dd = g.dimensionless or Dimensionless()
    dim = [
        ("S", "mass ratio m_slider / (rho A L)", ".6g"),
        ("xi", "length ratio r / L", ".6g"),
        ("mu2", "internal damping mu_c omega_1t / (2E)", ".6g"),
        ("mu3", "bearing friction", ".6g"),
        ("mu4", "slider friction", ".6g"),
    ]
    dim += [(n, t, ".6g") for n, t in (("eta", "slenderness sqrt(I/A) / L"),
                                         ("alpha2", "shear flexibility E / (k' G)"),
                                         ("alpha3", "rotary inertia J / (rho I)"))
            if has(getattr(dd, n))]
    rows = [[f"<code>{n}</code>", esc(t), num(getattr(dd, n), f)] for n, t, f in dim]
    rows.append(["variant", "form of the rod equation (docs/exact.md, docs/model.md, docs/distributed.md)",
                 text(g.variant)])
    if has(d.model.summary):
        # the model and its mode count, with where N was checked (study.runner.study_model)
        rows.append(["model", "the equations every section solves", text(d.model.summary)])
    right = table(["symbol", "dimensionless parameter", "value"], rows, {2})
    if not si:
        return (
            f"<p>The design is given in dimensionless form (no SI rod: speeds are shown as Omega "
            f"only).</p>{right}" + hardware(g.hardware)
        )
    ds, sc = g.si or SI(), g.scales or Scales()
    q = [
        ("L", "rod length between pins", "m", ".4g"),
        ("r", "crank radius", "m", ".4g"),
        ("E", "Young's modulus", "Pa", ".4g"),
        ("I", "second moment of area", "m^4", ".5g"),
        ("A", "cross-section area", "m^2", ".4g"),
        ("rho", "density", "kg/m^3", ".5g"),
        ("m_slider", "slider mass", "kg", ".4g"),
        ("mu_c", "Kelvin-Voigt damping", "Pa s", ".4g"),
        ("mu_b", "bearing friction", "N m s", ".4g"),
        ("mu_s", "slider friction", "N s/m", ".4g"),
        ("rhoAL", "rod mass rho A L", "kg", ".5g"),
        ("c", "outer-fibre distance", "m", ".4g"),
    ]
    q += [x for x in (("G", "shear modulus", "Pa", ".4g"), ("nu", "Poisson's ratio", "", ".3g"),
                      ("shear_coefficient", "shear coefficient k'", "", ".4g"),
                      ("J", "rotary inertia per length", "kg m", ".4g")) if has(getattr(ds, x[0]))]
    rows = [[f"<code>{k}</code>", esc(t), num(getattr(ds, k), f), esc(u)] for k, t, u, f in q]
    rows += [
        [
            "<code>allowable</code>",
            "allowable stress",
            num(ds.allowable_mpa, ".4g") if has(ds.allowable_mpa) else "not given",
            "MPa",
        ],
        [
            "<code>omega_1t</code>",
            "first flexural frequency",
            num(sc.omega_1t, ".6g"),
            "rad/s",
        ],
        ["<code>f_1t</code>", "the same in Hz", num(sc.f_1t_hz, ".5g"), "Hz"],
        [
            "",
            "crank speed at the first flexural frequency",
            num(sc.rpm_at_omega_1, ".6g"),
            "rpm",
        ],
        ["<code>P_E</code>", "Euler load pi^2 E I / L^2", num(sc.euler_load, ".4g"), "N"],
        ["", "validity bound of the deflection", num(sc.validity_mm, ".3g"), "mm"],
    ]
    left = table(["symbol", "SI quantity", "value", "unit"], rows, {2})
    return (
        f'<div class="grid2"><div><h3>The rod in SI units</h3>{left}</div>'
        f"<div><h3>Dimensionless design (section 2.4)</h3>{right}</div></div>"
        # the plausibility flags are in the verdict at the top when there is one
        + ("" if val(d.verdict.available) else hardware(g.hardware))
    )
