"""The sections of a report page: one renderer per section, listed in :data:`SECTIONS`.

A renderer is ``fn(r, figs) -> str``: ``r`` a :class:`~cranksynth.report._html.Renderer`
over the data dict (what data.json holds), ``figs`` the figures by name.  It
returns the section's HTML or ``""`` when the data have nothing for it; every
number it shows is a ``data-key`` span (``r.num``, ``r.text``, ``r.flag``), so
nothing on the page is computed here.  :func:`register_section` adds a
section (the N-mode rod's natural frequencies, a tolerance study...) without
touching the others.
"""

from __future__ import annotations

from collections.abc import Callable

from cranksynth.report._html import Renderer, esc, figure, table

# ---------------------------------------------------------------------------
# small pieces
# ---------------------------------------------------------------------------


def mults(r: Renderer, key: str) -> str:
    out = []
    for i, _ in enumerate(r.get(key) or []):
        re_ = r.num(f"{key}.{i}.0", "+.6f")
        im = r.get(f"{key}.{i}.1")
        out.append(re_ if not im else f"{re_} {r.num(f'{key}.{i}.1', '+.6f')}j")
    return ", ".join(out)


def si_on(r: Renderer) -> bool:
    """Whether the study has an SI rod (speeds in rpm, deflections in mm)."""
    return r.has("design.scales")


def stress_on(r: Renderer) -> bool:
    return r.has("design.scales.euler_load")


def beyond(r: Renderer, key: str) -> str:
    """A mark for an amplitude beyond the model's validity bound."""
    if r.get(key):
        return ' <span class="bad" title="beyond the validity bound of the model">(beyond the model)</span>'
    return ""


def speed(r: Renderer, omega_key: str, rpm_key: str | None = None, rel: str = "", fmt: str = ".5g") -> str:
    """ "Omega = x (y rpm)", with a relation ("<", ">") for a bound."""
    rel = {"<": "&lt; ", ">": "&gt; "}.get(rel, "")
    if si_on(r) and rpm_key and r.has(rpm_key):
        return f"{rel}{r.num(rpm_key, '.0f')}&nbsp;rpm (Omega {rel}{r.num(omega_key, fmt)})"
    return f"Omega {rel}{r.num(omega_key, fmt)}"


def sp_rows(r: Renderer, key: str, si: bool, stress: bool | None = None) -> list[list[str]]:
    rows = []
    stress = si and stress_on(r) if stress is None else stress
    for i, _ in enumerate(r.get(key) or []):
        k = f"{key}.{i}"
        row = [r.text(f"{k}.label"), r.text(f"{k}.kind"), r.num(f"{k}.omega", ".7f")]
        if si:
            row.append(r.num(f"{k}.rpm", ".1f"))
        row += [r.num(f"{k}.amplitude", ".5g") + beyond(r, f"{k}.beyond_validity")]
        if si:
            row.append(r.num(f"{k}.amplitude_mm", ".4g"))
        if stress:
            row.append(r.num(f"{k}.bending_mpa", ".4g") if r.has(f"{k}.bending_mpa") else "&ndash;")
        row += [mults(r, f"{k}.multipliers"), r.num(f"{k}.precision", ".1e")]
        rows.append(row)
    return rows


def sp_head(si: bool, stress: bool = False) -> tuple[list[str], set[int]]:
    head = (
        ["point", "kind", "Omega"]
        + (["rpm"] if si else [])
        + ["max |v|"]
        + (["max |v_mid| [mm]"] if si else [])
        + (["bending [MPa]"] if si and stress else [])
        + ["Floquet multipliers", "location bound"]
    )
    return head, set(range(2, len(head) - 2)) | {len(head) - 1}


def fig(r: Renderer, figs: dict, name: str, caption: str, alt: str) -> str:
    if name not in figs:
        return ""
    return figure(name, figs[name], caption, alt)


def failed(r: Renderer, section: str) -> str:
    """Why a section has no numbers, in one line: left out by the range rule (``not_studied``),
    or not computed (``reason``; the full message with its iteration history stays in
    data.json under ``error``)."""
    if r.has(f"{section}.not_studied"):
        return f'<div class="note">Not studied: {r.text(section + ".not_studied")}.</div>'
    if r.has(f"{section}.reason"):
        return f'<div class="fail">This section could not be computed: {r.text(section + ".reason")}.</div>'
    return ""


def warnings_of(r: Renderer, section: str) -> str:
    """The warnings raised while a section was computed, shown beside it."""
    ws = r.get(f"{section}.warnings") or []
    if not ws:
        return ""
    items = "".join(
        f"<li><code>{r.text(f'{section}.warnings.{i}.category')}</code>: "
        f"{r.text(f'{section}.warnings.{i}.message')}</li>"
        for i, _ in enumerate(ws)
    )
    return f'<div class="note">Warnings while computing this section:<ul>{items}</ul></div>'


def hardware(r: Renderer, key: str) -> str:
    """Values outside plausible hardware, as notes."""
    flags = r.get(key) or []
    out = []
    for i, _ in enumerate(flags):
        k = f"{key}.{i}"
        cls = "fail" if r.get(f"{k}.level") == "warning" else "note"
        out.append(f'<div class="{cls}"><b>{r.text(k + ".item")}</b>: {r.text(k + ".text")}</div>')
    return "".join(out)


# ---------------------------------------------------------------------------
# the verdict
# ---------------------------------------------------------------------------


def _judged(r: Renderer) -> str:
    """What the verdict is at: the operating speed, or the studied range's middle when the study
    gives no operating speed (never called an operating speed then)."""
    return "the operating speed" if r.get("verdict.operating_given", True) else "the studied range's middle"


def _margin_row(r: Renderer, k: str, title: str, far: tuple[str, ...] = ()) -> list[str]:
    if not r.has(k):
        return [esc(title), "none in the studied range" + _far_resonances(r, far), "", "", ""]
    side = r.get(f"{k}.side")
    where = {"inside": f"{_judged(r)} is inside", "above": "above", "below": "below"}[side]
    edge = speed(r, f"{k}.edge_omega", f"{k}.edge_rpm")
    margin = r.num(f"{k}.margin_rpm", "+.0f", "rpm") if si_on(r) else r.num(f"{k}.margin_omega", "+.4f")
    bound = " (a bound: the region runs past the computed range)" if r.get(f"{k}.bound") else ""
    return [
        esc(title),
        f"{r.text(k + '.label')}, {where}",
        edge,
        margin,
        r.num(f"{k}.margin_percent", "+.1f", "%") + bound,
    ]


def _far_resonances(r: Renderer, keys: tuple[str, ...]) -> str:
    """ "; the primary resonance, 55000 rpm, is far above the operating speed (16 times)" for
    those of the resonances ``keys`` that the studied range does not cover."""
    parts = []
    for i, res in enumerate(r.get("range.resonances") or []):
        if res["key"] in keys and not res["studied"] and res["side"] == "above" \
                and r.get("range.operating_given", True):
            k = f"range.resonances.{i}"
            at = speed(r, k + ".omega", k + ".rpm", fmt=".4g")
            parts.append(f"the {r.text(k + '.name')} at {at} is far above the operating speed "
                         f"({r.num(k + '.ratio', '.3g')} times)")
    return ("; " + "; ".join(parts)) if parts else ""


def _range_text(r: Renderer) -> str:
    """The studied range in rpm and why it is that range."""
    if not r.has("range"):
        return ""
    rng = " to ".join(speed(r, f"range.omega.{i}", f"range.rpm.{i}", fmt=".4g") for i in (0, 1))
    if r.get("range.centred"):
        why = (f"the operating speed's neighbourhood ({r.num('range.neighbourhood.0', 'g')} to "
               f"{r.num('range.neighbourhood.1', 'g')} times it) and every resonance below it or at most "
               f"{r.num('range.factor', 'g')} times above it, with a margin on each side (the rod's first "
               f"natural frequency at rest is Omega = {r.num('range.first_frequency', '.6g')})")
    elif not r.get("range.operating_given", True):
        why = "no operating speed was given (the notes say which range and why)"
    else:
        why = "the range the study gives (response.omega)"
    studied, far = [], []
    for i, res in enumerate(r.get("range.resonances") or []):
        k = f"range.resonances.{i}"
        item = f"the {r.text(k + '.name')} at {speed(r, k + '.omega', k + '.rpm', fmt='.4g')}"
        if r.get("range.operating_given", True):
            item += f" ({r.num(k + '.ratio', '.3g')} times the operating speed)"
        (studied if res["studied"] else far).append(item)
    out = f"<p><b>Speeds studied:</b> {rng}, {why}."
    if studied:
        out += " In it: " + "; ".join(studied) + "."
    if far:
        out += (" Not studied, far " + ("above" if r.get("range.centred") else "outside") + ": "
                + "; ".join(far) + ".")
    if r.has("response.validity_from"):
        out += (f" The response exceeds the model's validity bound (max |v| / L = "
                f"{r.num('design.validity', 'g')}) from "
                f"{speed(r, 'response.validity_from.omega', 'response.validity_from.rpm', fmt='.4g')} up: "
                "the numbers beyond it describe a rod that resonates badly, not a prediction.")
    return out + "</p>"


def _avoid_rows(r: Renderer) -> list[list[str]]:
    rows = []
    for i, _ in enumerate(r.get("speeds_to_avoid.rows") or []):
        k = f"speeds_to_avoid.rows.{i}"
        lo = speed(r, f"{k}.omega_from", f"{k}.rpm_from", r.get(f"{k}.relation_from"))
        hi = speed(r, f"{k}.omega_to", f"{k}.rpm_to", r.get(f"{k}.relation_to"))
        single = r.get(f"{k}.omega_from") == r.get(f"{k}.omega_to")
        rows.append([lo if single else f"{lo} to {hi}", r.text(f"{k}.label"), r.text(f"{k}.what")])
    return rows


def _advice(r: Renderer) -> str:
    items = []
    stress = "" if not si_on(r) else " mm"       # the unit of the amplitudes
    for i, _ in enumerate(r.get("verdict.runup_advice") or []):
        k = f"verdict.runup_advice.{i}"
        for j, _ in enumerate(r.get(f"{k}.jumps") or []):
            jk = f"{k}.jumps.{j}"
            amp = (
                r.num(f"{jk}.amplitude_mm", ".3g") if si_on(r) else r.num(f"{jk}.amplitude", ".3g")
            ) + stress
            to = r.num(f"{jk}.to_amplitude_mm", ".3g") if si_on(r) else r.num(f"{jk}.to_amplitude", ".3g")
            items.append(
                f"<li>on {r.text(jk + '.sweep')} the response reaches the fold "
                f"{r.text(jk + '.at')} at {speed(r, jk + '.omega', jk + '.rpm')} with {amp} and "
                f"jumps to the other stable response, {to}{stress}"
                + beyond(r, jk + ".beyond_validity") + "</li>"
            )
    if not items:
        return ""
    return (
        f"<p><b>Run-up and coast-down.</b> A fold region lies below {_judged(r)}: between its folds "
        "two stable responses coexist and the one the rod takes depends on the history. Pass through it "
        "quickly (the amplitudes on the page are steady states; a fast sweep does not reach them) and "
        "expect a jump:</p><ul>" + "".join(items) + "</ul>"
    )


def _gas_load_text(r: Renderer, k: str) -> str:
    """The slider force's paragraph of a stress section ``k`` (empty without a slider force):
    the peaks under gas plus inertia load, each with its crank angle, and the buckling ratio."""
    if not r.has(f"{k}.buckling_ratio"):
        return ""
    return (
        f"<p><b>Gas plus inertia load.</b> The slider force peaks at "
        f"{r.num(f'{k}.gas_force_max', '.4g')}&nbsp;N at a crank angle of "
        f"{r.num(f'{k}.gas_force_crank_deg', '.1f')}&nbsp;deg. At the operating speed the combined "
        f"(bending + axial) stress peaks at {r.num(f'{k}.combined_mpa', '.4g')}&nbsp;MPa at "
        f"{r.num(f'{k}.combined_crank_deg', '.1f')}&nbsp;deg, the bending stress at "
        f"{r.num(f'{k}.bending_mpa', '.4g')}&nbsp;MPa at {r.num(f'{k}.bending_crank_deg', '.1f')}&nbsp;deg, "
        f"and the compressive force at {r.num(f'{k}.compression_force', '.4g')}&nbsp;N at "
        f"{r.num(f'{k}.compression_crank_deg', '.1f')}&nbsp;deg: "
        f"{r.num(f'{k}.buckling_ratio', '.3g')} of the rod's static buckling load "
        f"{r.num(f'{k}.buckling_load', '.4g')}&nbsp;N (Engesser's, the Euler load with the shear "
        f"correction; docs/slider-force.md). Crank angles are Omega t, 0&nbsp;deg with the crank pin "
        f"on the slider's side of the crank axis.</p>"
    )


def section_verdict(r: Renderer, figs: dict) -> str:
    if not r.get("verdict.available"):
        return failed(r, "verdict") or "<p>No verdict: the operating-speed section failed.</p>"
    status = r.get("verdict.status")
    cls = {"ok": "ok", "caution": "warn", "not ok": "bad"}[status]
    si = si_on(r)
    head = (
        f'<p class="verdict"><span class="{cls}" data-key="verdict.status" data-fmt="str">'
        f"{esc(status)}</span> at "
        + (f"the operating speed {speed(r, 'verdict.omega', 'verdict.rpm')}: "
           if r.get("verdict.operating_given", True) else
           f"{speed(r, 'verdict.omega', 'verdict.rpm')}, the middle of the studied range (no operating "
           "speed was given): ")
        + f"the periodic response is {r.flag('verdict.stable', 'stable', 'UNSTABLE')}, "
        + (
            f"{r.num('verdict.amplitude_mm', '.3g')}&nbsp;mm at mid-span"
            if si
            else f"max |v| = {r.num('verdict.amplitude', '.4g')}"
        )
    )
    if r.has("verdict.stress"):
        head += (
            f", a bending stress of {r.num('verdict.stress.bending_mpa', '.4g')}&nbsp;MPa "
            f"({r.num('verdict.stress.combined_mpa', '.4g')}&nbsp;MPa with the axial stress)"
        )
        if r.has("verdict.stress.safety_factor"):
            head += (
                f", safety factor {r.num('verdict.stress.safety_factor', '.3g')} against "
                f"{r.num('verdict.stress.allowable_mpa', '.4g')}&nbsp;MPa"
            )
    head += ".</p>"
    out = [head, _gas_load_text(r, "verdict.stress"), _range_text(r)]
    for key in ("reasons", "cautions"):
        items = r.get(f"verdict.{key}") or []
        if items:
            out.append(
                f'<ul class="{"bad" if key == "reasons" else "warn"}">'
                + "".join(f"<li>{r.text(f'verdict.{key}.{i}')}</li>" for i, _ in enumerate(items))
                + "</ul>"
            )
    if r.has("verdict.stress") and not r.get("verdict.stress.valid"):
        out.append(
            f'<div class="fail">The amplitude at {_judged(r)} exceeds the validity bound of the '
            f"model, max |v| / L = {r.num('verdict.stress.validity', 'g')}: the numbers describe a "
            "rod that resonates badly, not a prediction.</div>"
        )
    rows = [
        _margin_row(r, "verdict.nearest.fold_region", "nearest fold region (jump)", ("primary",)),
        _margin_row(r, "verdict.nearest.instability", "nearest instability interval", ("parametric",)),
        _margin_row(r, "verdict.nearest.superharmonic", "nearest superharmonic peak",
                    ("superharmonic_3", "superharmonic_2")),
    ]
    of = _judged(r)
    out.append(
        f"<h3>Margins of {of}</h3>"
        + table(["to the", "which", "its nearest end", "margin", f"of {of}"], rows, {3, 4})
    )
    rows = _avoid_rows(r)
    thr = r.num("speeds_to_avoid.threshold", "g")
    out.append(
        "<h3>Speeds to avoid</h3>"
        + (table(["speed", "from", "what happens"], rows) if rows else "<p>None in the studied range.</p>")
        + f'<p class="small">From the located folds and period doublings of the response, the '
        f"principal parametric instability interval, and the superharmonic peaks of the run-up sweep "
        f"whose harmonic is at least {thr} of the first harmonic at that speed.</p>"
    )
    out.append(_advice(r))
    out.append(hardware(r, "design.hardware"))
    if r.has("verdict.stress.euler_ratio") and not r.has("verdict.stress.buckling_ratio"):
        out.append(
            f"<p>Buckling: the largest compressive axial force at {_judged(r)} is "
            f"{r.num('verdict.stress.compression_force', '.4g')}&nbsp;N, "
            f"{r.num('verdict.stress.euler_ratio', '.3g')} of the Euler load "
            f"{r.num('verdict.stress.euler_load', '.4g')}&nbsp;N (docs/strength.md).</p>"
        )
    return "".join(out)


# ---------------------------------------------------------------------------
# design, response, operating speed, instability
# ---------------------------------------------------------------------------


def section_design(r: Renderer, figs: dict | None = None) -> str:
    si = si_on(r)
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
            if r.has(f"design.dimensionless.{n}")]
    rows = [[f"<code>{n}</code>", esc(t), r.num(f"design.dimensionless.{n}", f)] for n, t, f in dim]
    rows.append(["variant", "form of the rod equation (docs/exact.md, docs/model.md, docs/distributed.md)",
                 r.text("design.variant")])
    if r.has("model.summary"):
        # the model and its mode count, with where N was checked (study.runner.study_model)
        rows.append(["model", "the equations every section solves", r.text("model.summary")])
    right = table(["symbol", "dimensionless parameter", "value"], rows, {2})
    if not si:
        return (
            f"<p>The design is given in dimensionless form (no SI rod: speeds are shown as Omega "
            f"only).</p>{right}" + hardware(r, "design.hardware")
        )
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
                      ("J", "rotary inertia per length", "kg m", ".4g")) if r.has(f"design.si.{x[0]}")]
    rows = [[f"<code>{k}</code>", esc(t), r.num(f"design.si.{k}", f), esc(u)] for k, t, u, f in q]
    rows += [
        [
            "<code>allowable</code>",
            "allowable stress",
            r.num("design.si.allowable_mpa", ".4g") if r.has("design.si.allowable_mpa") else "not given",
            "MPa",
        ],
        [
            "<code>omega_1t</code>",
            "first flexural frequency",
            r.num("design.scales.omega_1t", ".6g"),
            "rad/s",
        ],
        ["<code>f_1t</code>", "the same in Hz", r.num("design.scales.f_1t_hz", ".5g"), "Hz"],
        [
            "",
            "crank speed at the first flexural frequency",
            r.num("design.scales.rpm_at_omega_1", ".6g"),
            "rpm",
        ],
        ["<code>P_E</code>", "Euler load pi^2 E I / L^2", r.num("design.scales.euler_load", ".4g"), "N"],
        ["", "validity bound of the deflection", r.num("design.scales.validity_mm", ".3g"), "mm"],
    ]
    left = table(["symbol", "SI quantity", "value", "unit"], rows, {2})
    return (
        f'<div class="grid2"><div><h3>The rod in SI units</h3>{left}</div>'
        f"<div><h3>Dimensionless design (section 2.4)</h3>{right}</div></div>"
        # the plausibility flags are in the verdict at the top when there is one
        + ("" if r.get("verdict.available") else hardware(r, "design.hardware"))
    )


def _bands(r: Renderer) -> str:
    ui = r.get("response.unstable_intervals") or []
    if not ui:
        return ""
    items = []
    for i, _ in enumerate(ui):
        k = f"response.unstable_intervals.{i}"
        lo = speed(r, f"{k}.from.omega", f"{k}.from.rpm", r.get(f"{k}.from.relation"), ".7f")
        hi = speed(r, f"{k}.to.omega", f"{k}.to.rpm", r.get(f"{k}.to.relation"), ".7f")
        beside = [_checked_end(r, f"{k}.{e}") for e in ("from", "to") if r.get(f"{k}.{e}.checked.stable")]
        items.append(f"<li>{r.text(k + '.from.label')} to {r.text(k + '.to.label')}: {lo} to {hi}"
                     + "".join(beside) + "</li>")
    return (
        "<p>The period-1 response is unstable between these located special points. An end at the "
        "computed range's bound is checked by the orbit found from rest there (as <code>cranksynth "
        "orbit</code> finds it): where that orbit is unstable too the band runs past the range and the "
        "end is shown as a bound; where it is stable the band is an unstable branch beside it and stops "
        "there.</p><ul>" + "".join(items) + "</ul>"
    )


def _checked_end(r: Renderer, k: str) -> str:
    """The orbit found from rest at a band's end on the range bound, where it is stable."""
    amp = r.num(f"{k}.checked.amplitude", ".5g")
    mm = f" ({r.num(f'{k}.checked.amplitude_mm', '.4g')} mm)" if r.get(f"{k}.checked.amplitude_mm") else ""
    return f"; at the {r.text(k + '.label')} the orbit found from rest is stable, max |v| = {amp}{mm}"


def _pd_table(r: Renderer) -> str:
    pb = r.get("pd_branches.branches") or []
    if not pb:
        return ""
    si = si_on(r)
    rows, wild = [], []
    for i, _ in enumerate(pb):
        k = f"pd_branches.branches.{i}"
        sps = (
            ", ".join(
                f"{r.text(f'{k}.special_points.{j}.label')} at Omega "
                f"{r.num(f'{k}.special_points.{j}.omega', '.6f')}"
                for j, _ in enumerate(r.get(f"{k}.special_points") or [])
            )
            or "&ndash;"
        )
        amp = r.num(f"{k}.max_amplitude_mm", ".4g") + "&nbsp;mm" if si else r.num(f"{k}.max_amplitude", ".4g")
        rows.append(
            [
                r.text(f"{k}.from"),
                r.num(f"{k}.from_omega", ".7f"),
                r.num(f"{k}.n_points", "d"),
                f"{r.num(f'{k}.omega_min', '.5f')} to {r.num(f'{k}.omega_max', '.5f')}",
                amp + beyond(r, f"{k}.beyond_validity"),
                sps,
                r.text(f"{k}.stop_reason"),
            ]
        )
        if r.get(f"{k}.beyond_validity"):
            wild.append(r.text(f"{k}.from"))
    out = "<h3>Period-2 branches</h3>" + _pd_bounded(r) + table(
        ["from", "Omega at the PD", "points", "Omega range", "largest amplitude", "special points", "end"],
        rows,
        {1, 2},
    )
    if wild:
        out += (
            '<div class="note">The period-2 branch from ' + ", ".join(wild) + " reaches amplitudes beyond "
            f"the model's validity bound (max |v| / L = {r.num('design.validity', 'g')}): that part is "
            "drawn for completeness, not as a prediction; the rod there would resonate far beyond its "
            "elastic range.</div>"
        )
    return out


def _pd_bounded(r: Renderer) -> str:
    """What a distributed rod's bounded period-2 branches cover (the window, the step limit,
    each branch cut by it)."""
    b = "pd_branches.bounded"
    if not r.has(b + ".omega"):
        return ""
    rng = f"Omega {r.num(b + '.omega.0', '.6g')} to {r.num(b + '.omega.1', '.6g')}"
    if si_on(r):
        rng += f" ({r.num(b + '.rpm.0', '.0f')} to {r.num(b + '.rpm.1', '.0f')} rpm)"
    cut = []
    for i, row in enumerate(r.get("pd_branches.branches") or []):
        if row.get("stop") == "max_steps":
            k = f"pd_branches.branches.{i}"
            cut.append(f"{r.text(k + '.from')} (Omega {r.num(k + '.omega_min', '.6g')} to "
                       f"{r.num(k + '.omega_max', '.6g')})")
    end = (
        "the step limit stopped the branch from " + ", ".join(cut) + ": it covers only that range."
        if cut
        else "each branch ended at that window or rejoined the period-1 response."
    )
    return (
        f"<p>For the distributed rod the period-2 branches are followed over {rng} only: the located "
        f"period doublings widened by {r.num(b + '.window', 'g')} of their spread on each side, inside the "
        f"response range, at most {r.num(b + '.max_steps', 'd')} continuation steps each; {end}</p>"
    )


def section_response(r: Renderer, figs: dict) -> str:
    if not r.has("response"):
        return failed(r, "response")
    si = si_on(r)
    rng = f"Omega = {r.num('response.omega_range.0', 'g')} to {r.num('response.omega_range.1', 'g')}"
    if si:
        rng += f" ({r.num('response.rpm_range.0', '.0f')} to {r.num('response.rpm_range.1', '.0f')} rpm)"
    out = [
        warnings_of(r, "response"),
        f"<p>The periodic response was continued by pseudo-arclength over {rng}: "
        f"{r.num('response.n_points', 'd')} points, stopped because: {r.text('response.stop_reason')}. "
        f"Its largest amplitude is max |v| = {r.num('response.peak.amplitude', '.5g')}"
        + (f" ({r.num('response.peak.amplitude_mm', '.4g')} mm at mid-span)" if si else "")
        + f" at Omega = {r.num('response.peak.omega', '.5g')}"
        + (f" ({r.num('response.peak.rpm', '.0f')} rpm)" if si else "")
        + beyond(r, "response.peak.beyond_validity")
        + ".</p>",
    ]
    if r.get("response.peak.other_orbit"):
        c = "response.peak.end_check"
        found = (f"another one: max |v| = {r.num(c + '.amplitude', '.5g')}"
                 + (f" ({r.num(c + '.amplitude_mm', '.4g')} mm)" if si and r.get(c + ".amplitude_mm") else "")
                 + (", stable" if r.get(c + ".stable") else ", unstable")) if r.get(c + ".found") else \
            "none (no periodic orbit converges there from the default starts)"
        out.append(f'<div class="note">That largest amplitude is at an end of the range, on an orbit the '
                   f"branch reached by continuation; the orbit found from rest at that speed is {found}. "
                   "Both coexist there; which one the rod is on depends on how it got there.</div>")
    head, right = sp_head(si, stress_on(r))
    rows = sp_rows(r, "response.special_points", si)
    out.append("<h3>Special points of the period-1 response</h3>")
    out.append(table(head, rows, right) if rows else "<p>No special points in the range.</p>")
    out.append(_bands(r))
    out.append(failed(r, "pd_branches"))
    out.append(_pd_table(r))
    cap = (
        "<b>Frequency response.</b> Amplitude max |v| of the periodic response against the frequency "
        "ratio Omega (crank speed on the top axis): solid stable, dashed unstable; circles are folds "
        "(LP), squares period doublings (PD). The period-2 branches born at the PDs are drawn too. The "
        "amplitude axis is linear near zero and logarithmic above"
        + (f"; above the dotted line (max |v| / L = {r.num('design.validity', 'g')}) the amplitudes are "
           "beyond the model's validity." if r.get("response.n_beyond_validity") or any(
               b.get("beyond_validity") for b in (r.get("pd_branches.branches") or [])) else ".")
    )
    out.append(fig(r, figs, "response", cap, "frequency response"))
    cap = (
        "<b>Stability along the branches.</b> The largest modulus of the Floquet multipliers; above 1 "
        "(shaded between the located special points) the period-1 response is unstable. Folds cross 1 "
        "with a multiplier +1, period doublings with -1."
    )
    out.append(fig(r, figs, "stability", cap, "spectral radius along the branch"))
    return "".join(out)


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


def _interval_rows(r: Renderer) -> list[list[str]]:
    si = si_on(r)
    rows = []
    if _neither_end(r):
        span = (f"Omega {r.num('instability.omega_range.0', '.4g')} to "
                f"{r.num('instability.omega_range.1', '.4g')}")
        for key in ("PD1", "PD2", "width"):
            rows.append([key, f"not found in {span}", "&ndash;", ""])
        return rows
    for key in ("pd1", "pd2"):
        if r.get(f"instability.{key}") is None:
            b = next(
                (i for i, x in enumerate(r.get("instability.bounds") or []) if x.get("end") == key.upper()),
                None,
            )
            if b is None:
                rows.append([key.upper(), "&ndash;", "&ndash;", ""])
                continue
            k = f"instability.bounds.{b}"
            rel = {"<": "&lt; ", ">": "&gt; "}[r.get(k + ".relation")]
            rows.append(
                [
                    f"{key.upper()} (beyond the search range)",
                    rel + r.num(k + ".omega", ".7f"),
                    (rel + r.num(k + ".rpm", ".1f")) if si else "&ndash;",
                    "",
                ]
            )
            continue
        rows.append(
            [
                r.text(f"instability.{key}.label"),
                r.num(f"instability.{key}.omega", ".7f"),
                r.num(f"instability.{key}.rpm", ".1f") if si else "&ndash;",
                r.num(f"instability.{key}.amplitude", ".5g"),
            ]
        )
    lower = r.get("instability.status") == "bound"
    rows.append(
        [
            "width" + (" (a lower bound)" if lower else ""),
            ("&ge; " if lower else "") + r.num("instability.width", ".6f"),
            (("&ge; " if lower else "") + r.num("instability.width_rpm", ".1f")) if si else "&ndash;",
            "",
        ]
    )
    return rows


def _neither_end(r: Renderer) -> bool:
    """A BOUND interval with neither period doubling located: its width is the search range's."""
    return (r.get("instability.status") == "bound" and r.get("instability.pd1") is None
            and r.get("instability.pd2") is None)


def section_instability(r: Renderer, figs: dict) -> str:
    if not r.has("instability") or r.has("instability.not_studied"):
        return failed(r, "instability")
    out = [warnings_of(r, "instability")]
    status = r.get("instability.status")
    if status == "no_interval":
        out.append(
            f"<p>The response at Omega = {r.num('instability.near', 'g')} is stable against period "
            "doubling: there is no principal parametric instability interval at this design "
            f"(width {r.num('instability.width', 'g')}).</p>"
        )
    elif status == "other_instability":
        out.append(
            f"<p>The response at Omega = {r.num('instability.near', 'g')} is unstable for another "
            "reason than period doubling (a multiplier beyond +1): there is no parametric interval to "
            "measure.</p>"
        )
    elif _neither_end(r):
        span = f"{r.num('instability.omega_range.0', '.4g')} to {r.num('instability.omega_range.1', '.4g')}"
        out.append(
            f"<p>Principal parametric resonance near Omega = {r.num('instability.near', 'g')}: the period-1 "
            "response there is period-doubling unstable, and neither period doubling bounding that "
            f"instability was found in the searched range Omega {span}, so the interval's ends and width "
            "are not known (the instability covers at least the part of the range the branch "
            "followed).</p>"
        )
        out.append(table(["", "Omega", "rpm", "max |v|"], _interval_rows(r), {1, 2, 3}))
    else:
        span = f"{r.num('instability.omega_range.0', '.4g')} to {r.num('instability.omega_range.1', '.4g')}"
        out.append(
            f"<p>Principal parametric resonance near Omega = {r.num('instability.near', 'g')}, searched "
            f"over Omega {span}: the period-1 response loses stability at PD1 and regains it at PD2 "
            f"(both ends located: {r.flag('instability.complete', good=None)}).</p>"
        )
        out.append(table(["", "Omega", "rpm", "max |v|"], _interval_rows(r), {1, 2, 3}))
    out.append(failed(r, "tongue"))
    if r.get("tongue.available"):
        par = esc(r.get("tongue.parameter"))
        tip = ""
        if r.has("tongue.tip"):
            tip = (
                f" The tongue's tip, the least {par} at which this damped rod can be parametrically "
                f"unstable, is at {par} = {r.num('tongue.tip.value', '.5g')}, Omega = "
                f"{r.num('tongue.tip.omega', '.5g')}"
            )
            if r.has("tongue.tip.crank_radius_mm"):
                tip += f" (a crank radius of {r.num('tongue.tip.crank_radius_mm', '.3g')} mm)"
            tip += (
                f"; this design's {par} = {r.num('tongue.design_value', '.5g')} is "
                f"{r.num('tongue.margin_factor', '.3g')} times that."
            )
        out.append(
            f"<p>The PD curve was continued in (Omega, {par}) with "
            f"{r.num('tongue.n_points', 'd')} points ({r.text('tongue.stop_reason')}).{tip}</p>"
        )
        out.append(_tongue_bounded(r, par))
        cap = (
            f"<b>Instability tongue.</b> The period-doubling curve in the (Omega, {par}) plane: inside "
            "(shaded, closed along the plot's bounds where the curve leaves them) the period-1 response is "
            "parametrically unstable. The dashed line is this design; its intersections are PD1 and PD2 of "
            "the table above; the triangle marks the tip."
        )
        out.append(fig(r, figs, "tongue", cap, "instability tongue"))
    elif r.has("tongue.note"):
        out.append(f"<p>{r.text('tongue.note')}</p>")
    return "".join(out)


def _tongue_bounded(r: Renderer, par: str) -> str:
    """What a distributed rod's bounded tongue covers (its bounds, the step limit, complete or not)."""
    b = "tongue.bounded"
    if not r.has(b):
        return ""
    given = []
    if not r.get(b + ".given_bounds"):
        given.append(f"{par} from 0 to {r.num(b + '.factor', 'g')} times the design's")
    if not r.get(b + ".given_omega"):
        given.append(f"Omega over the located PD1 and PD2 widened by {r.num(b + '.window', 'g')} of the "
                     "interval's width on each side")
    why = (f" The distributed rod's default bounds: {'; '.join(given)}." if given
           else " The bounds are the study's tongue.bounds and tongue.omega.")
    def mm(key: str) -> str:
        if not r.has(key):
            return ""
        return f" (crank radius {r.num(key + '.0', '.4g')} to {r.num(key + '.1', '.4g')} mm)"

    def rpm(key: str) -> str:
        if not r.has(key):
            return ""
        return f" ({r.num(key + '.0', '.0f')} to {r.num(key + '.1', '.0f')} rpm)"

    cov = (
        f"{par} {r.num(b + '.covered.0', '.5g')} to {r.num(b + '.covered.1', '.5g')}{mm(b + '.covered_mm')}, "
        f"Omega {r.num(b + '.omega_covered.0', '.6g')} to {r.num(b + '.omega_covered.1', '.6g')}"
        f"{rpm(b + '.omega_covered_rpm')}"
    )
    if r.get("tongue.complete"):
        end = f"both ends of the curve left those bounds; it covers {cov}."
    else:
        end = f"the curve stopped inside them ({r.text('tongue.stop_reason')}); it covers only {cov}."
    return (
        f"<p>For the distributed rod the tongue is continued over {par} "
        f"{r.num('tongue.bounds.0', '.5g')} to {r.num('tongue.bounds.1', '.5g')}{mm(b + '.bounds_mm')} "
        f"and Omega {r.num('tongue.omega_bounds.0', '.6g')} to {r.num('tongue.omega_bounds.1', '.6g')}"
        f"{rpm(b + '.omega_bounds_rpm')}, at most {r.num(b + '.max_steps', 'd')} steps each way "
        f"from the PD: {end}{why}</p>"
    )


def section_superharmonic(r: Renderer, figs: dict) -> str:
    out = [failed(r, "superharmonic")]
    si = r.has("design.scales")
    if r.has("superharmonic.curves"):
        rows = []
        for i, _ in enumerate(r.get("superharmonic.curves")):
            k = f"superharmonic.curves.{i}"
            rows.append(
                [r.num(f"{k}.order", "d"), r.num(f"{k}.omega", ".6g")]
                + ([r.num(f"{k}.rpm", ".1f")] if si else [])
                + [r.num(f"{k}.at_design", ".4e")]
                + ([r.num(f"{k}.at_design_mm", ".4g")] if si else [])
                + [r.num(f"{k}.grid_min_S", ".4g"), r.num(f"{k}.grid_min_amplitude", ".4e")]
            )
        head = (
            ["harmonic k", "Omega"]
            + (["rpm"] if si else [])
            + ["2|c_k| at this design"]
            + (["[mm]"] if si else [])
            + ["S of the smallest on the grid", "smallest 2|c_k|"]
        )
        n_s = len(r.get("superharmonic.S"))
        bounded = ""
        if r.has("superharmonic.bounded") and r.get("superharmonic.n_asked") != n_s:
            bounded = (
                " For the distributed rod at most "
                f"{r.num('superharmonic.bounded.max_points', 'd')} values of S are computed (the study "
                f"asked for {r.num('superharmonic.n_asked', 'd')}); the smallest amplitude below is the "
                "smallest at those values."
            )
        out.append(
            f"<p>The superharmonic resonances: the k-th harmonic of the response at Omega = 1/k, "
            f"against the mass ratio S over a grid of {r.num('superharmonic.n_points', 'd')} values from "
            f"{r.num('superharmonic.S.0', 'g')} to "
            f"{r.num('superharmonic.S.' + str(n_s - 1), 'g')}.{bounded}</p>"
        )
        out.append(table(head, rows, set(range(len(head)))))
        parts = [
            f"order {r.num(f'superharmonic.curves.{i}.order', 'd')} at Omega = "
            f"{r.num(f'superharmonic.curves.{i}.omega', '.4g')}"
            for i, _ in enumerate(r.get("superharmonic.curves"))
        ]
        cap = (
            "<b>Superharmonic amplitudes against the mass ratio.</b> One panel per harmonic ("
            + "; ".join(parts)
            + "), amplitude 2|c_k| on a log scale, from periodic orbits along the S "
            f"grid. The dashed line is this design (S = {r.num('superharmonic.design_S', '.4g')})"
            "; where available, the multiple-scales S that suppresses the superharmonic and the optimized "
            "S are marked."
        )
        out.append(fig(r, figs, "superharmonic", cap, "superharmonic amplitudes against S"))
    out.append(failed(r, "harmonics"))
    if r.has("harmonics.amplitude"):
        peaks = r.get("harmonics.superharmonic_peaks") or []
        rows = []
        for i, _ in enumerate(peaks):
            k = f"harmonics.superharmonic_peaks.{i}"
            rows.append(
                [r.num(f"{k}.order", "d"), r.num(f"{k}.omega", ".5g")]
                + ([r.num(f"{k}.rpm", ".1f")] if si else [])
                + [r.num(f"{k}.amplitude", ".4e")]
                + ([r.num(f"{k}.amplitude_mm", ".4g")] if si else [])
            )
        if rows:
            out.append("<h3>Superharmonic peaks along the run-up</h3>")
            out.append(
                table(
                    ["harmonic k", "Omega of the peak"]
                    + (["rpm"] if si else [])
                    + ["2|c_k|"]
                    + (["[mm]"] if si else []),
                    rows,
                    set(range(5)),
                )
            )
        cap = (
            "<b>Harmonic content of the response</b> from Omega = "
            f"{r.num('harmonics.omega_range.0', '.3g')} to {r.num('harmonics.omega_range.1', '.3g')} "
            f"({r.num('harmonics.n_points', 'd')} periodic orbits, each started from the previous one as "
            "in a run-up): amplitudes 2|c_k| of the first "
            f"{r.num('harmonics.kmax', 'd')} harmonics of the crank frequency. The k-th harmonic peaks "
            "near Omega = 1/k (dotted lines): the superharmonic resonances."
        )
        out.append(fig(r, figs, "harmonics", cap, "harmonic content"))
    return "".join(out)


def _modal_crossings(r: Renderer, si: bool) -> str:
    rows = []
    for i, _ in enumerate(r.get("modal.crossings") or []):
        k = f"modal.crossings.{i}"
        rows.append([r.num(f"{k}.order", "d"), r.num(f"{k}.mode", "d"), r.num(f"{k}.omega", ".6f")]
                    + ([r.num(f"{k}.rpm", ".1f")] if si else [])
                    + [r.num(f"{k}.frequency", ".6g"),
                       r.flag(f"{k}.modelled", "in the model", "left out", good=True)])
    if not rows:
        return "<p>No crank order meets a natural frequency inside the range.</p>"
    head = ["crank order k", "mode j", "Omega"] + (["rpm"] if si else []) + ["omega_j / omega_1t", "mode"]
    return table(head, rows, {0, 1, 2, 3} if si else {0, 1, 2})


def _modal_convergence(r: Renderer, si: bool) -> str:
    ns = [str(n) for n in r.get("modal.convergence.modes") or []]
    if not ns:
        return ""
    fam = r.get("modal.convergence.model") or "galerkin"
    if fam == "galerkin":
        out = [f"<h3>Modal convergence: {' and '.join(ns)} Galerkin modes</h3>",
               "<p>Each special point of the frequency response with "
               + " and ".join(f"N = {n}" for n in ns) + " modes of the Galerkin rod over the same range"
               + ("" if r.get("modal.variant") == "galerkin" else
                  f" (N = 1 is the Galerkin single-mode equation, beside the {r.text('modal.variant')} form "
                  "the other sections use; docs/model.md)") + ".</p>"]
    else:
        # a loaded exact rod against itself with more modes (the Galerkin rods carry no load)
        out = [f"<h3>Modal convergence: {' and '.join(ns)} modes</h3>",
               "<p>Each special point of the frequency response with "
               + " and ".join(f"N = {n}" for n in ns)
               + f" modes of the study's {r.text('modal.convergence.model')} rod over the same range "
               "(its pin offset and slider force included).</p>"]
    rows = []
    for i, _ in enumerate(r.get("modal.convergence.rows") or []):
        k = f"modal.convergence.rows.{i}"
        row = [r.text(f"{k}.label")]
        for n in ns:
            row.append(r.num(f"{k}.omega.{n}", ".7f"))
            if si:
                row.append(r.num(f"{k}.rpm.{n}", ".1f"))
        row.append(r.num(f"{k}.change.{ns[-1]}", "+.2e"))
        rows.append(row)
    wrow = ["instability width"]
    for n in ns:
        wrow.append(_modal_width(r, f"modal.convergence.widths.{n}"))
        if si:
            wrow.append("")
    wrow.append("")
    rows.append(wrow)
    head = ["point"] + [h for n in ns for h in ([f"Omega, N = {n}"] + ([f"rpm, N = {n}"] if si else []))]
    head.append(f"change N = {ns[0]} to {ns[-1]}")
    out.append(table(head, rows, set(range(1, len(head)))))
    new = r.get("modal.convergence.new_points") or []
    if new:
        items = ", ".join(f"{r.text(f'modal.convergence.new_points.{i}.label')} at Omega "
                          f"{r.num(f'modal.convergence.new_points.{i}.omega', '.5f')}"
                          for i, _ in enumerate(new))
        out.append(f'<div class="note">Only with {ns[-1]} modes: {items}. The {ns[0]}-mode model does '
                   "not see these points.</div>")
    return "".join(out)


def _modal_width(r: Renderer, k: str) -> str:
    """A width of the modal table by its status: exact, a lower bound (one end beyond the
    search range), or not found (neither end in it)."""
    if not r.has(k):
        return "&ndash;"
    status = r.get(k + ".status")
    if status == "bound" and r.get(k + ".pd1") is None and r.get(k + ".pd2") is None:
        return (f"not found in Omega {r.num(k + '.omega_range.0', '.4g')} to "
                f"{r.num(k + '.omega_range.1', '.4g')}")
    if status == "bound":
        return "&ge; " + r.num(k + ".width", ".6f")
    if status == "other_instability":
        return "&ndash; (another instability)"
    return r.num(k + ".width", ".6f")


def section_modal(r: Renderer, figs: dict) -> str:
    out = [failed(r, "modal")]
    if not r.has("modal.crossings"):
        return "".join(out)
    si = si_on(r)
    n_rest = len(r.get("modal.at_rest") or [])
    freqs = ", ".join(r.num(f"modal.at_rest.{i}", ".5g") + (
        f" ({r.num(f'modal.at_rest_hz.{i}', '.4g')}&nbsp;Hz)" if si else "") for i in range(n_rest))
    n_ax = len(r.get("modal.at_rest_axial") or [])
    if n_ax:
        axial = ", ".join(r.num(f"modal.at_rest_axial.{i}", ".5g") + (
            f" ({r.num(f'modal.at_rest_axial_hz.{i}', '.4g')}&nbsp;Hz)" if si else "") for i in range(n_ax))
        freqs = f"transverse {freqs}; axial {axial}"
    out.append(f"<p>The natural frequencies of the rod at rest, in units of its first flexural frequency: "
               f"{freqs}. The model of this study has {r.num('modal.model_modes', 'd')} flexural "
               f"mode{'' if r.get('modal.model_modes') == 1 else 's'}; the "
               f"Campbell diagram draws {r.num('modal.modes_shown', 'd')}, so that a crank order meeting a "
               "mode the model leaves out is seen. Each crossing is a speed where the k-th harmonic of the "
               "crank motion excites a mode (frozen-crank-angle averaging of the linearized rod; "
               "docs/numerics.md).</p>")
    for i, _ in enumerate(r.get("modal.near_operating") or []):
        k = f"modal.near_operating.{i}"
        out.append(f"<p>The operating speed is {r.num(f'{k}.margin_percent', '+.2f')} % off the crank-order "
                   f"{r.num(f'{k}.order', 'd')} excitation of mode {r.num(f'{k}.mode', 'd')} "
                   f"at {speed(r, f'{k}.omega', f'{k}.rpm', fmt='.5f')}, a mode this model leaves out.</p>")
    if r.has("modal.operating_check"):
        k = "modal.operating_check"
        mm = (f" ({r.num(f'{k}.amplitude_mm', '.4g')} and {r.num(f'{k}.amplitude_more_mm', '.4g')}&nbsp;mm)"
              if si else "")
        cls = "note" if not r.get(f"{k}.converged") else "info"
        out.append(f'<div class="{cls}">At the operating speed, the largest deflection over the span is '
                   f"{r.num(f'{k}.amplitude', '.5g')} with this model and "
                   f"{r.num(f'{k}.amplitude_more', '.5g')} "
                   f"with {r.num(f'{k}.modes', 'd')} modes{mm}: a change of "
                   f"{r.num(f'{k}.relative_change', '+.2%')}; stable: {r.flag(f'{k}.stable', good=None)} and "
                   f"{r.flag(f'{k}.stable_more', good=None)}. "
                   f"{r.flag(f'{k}.converged', 'Converged in the modes', 'Not converged in the modes')} "
                   f"(change within {r.num(f'{k}.threshold', '.0%')}, same stability).</div>")
    out.append(_modal_crossings(r, si))
    cap = ("<b>Campbell diagram.</b> Natural frequencies (solid: in the model; dashed: left out) and the "
           "crank-order lines k Omega against the speed; circles mark the crossings (open: a mode left out)"
           "; the dotted line is the operating speed.")
    out.append(fig(r, figs, "campbell", cap, "Campbell diagram"))
    out.append(_modal_convergence(r, si))
    out.append(warnings_of(r, "modal"))
    return "".join(out)


def _distributed_frequencies(r: Renderer, si: bool) -> str:
    rows = []
    for i, _ in enumerate(r.get("distributed.frequencies") or []):
        k = f"distributed.frequencies.{i}"
        tr = r.get(f"{k}.kind") == "transverse"
        rows.append([r.text(f"{k}.kind"), r.num(f"{k}.mode", "d"), r.num(f"{k}.omega", ".7g")]
                    + ([r.num(f"{k}.hz", ".5g")] if si else [])
                    + [r.num(f"{k}.euler_bernoulli", "g") if tr else "&ndash;",
                       r.num(f"{k}.relative_change", "+.3%") if tr else "&ndash;"])
    head = ["kind", "mode", "omega / omega_1t"] + (["Hz"] if si else []) + ["Euler-Bernoulli", "change"]
    return table(head, rows, set(range(1, len(head))))


def _distributed_operating(r: Renderer, si: bool) -> str:
    rows = []
    for i, _ in enumerate(r.get("distributed.operating.models") or []):
        k = f"distributed.operating.models.{i}"
        name = r.get(f"{k}.model")
        label = ("distributed rod" if name == "distributed"
                 else f"Galerkin rod, N = {r.get(f'{k}.modes')}")
        rows.append([esc(label), r.num(f"{k}.amplitude", ".6g")]
                    + ([r.num(f"{k}.amplitude_mm", ".4g")] if si else [])
                    + [r.num(f"{k}.harmonic_1", ".6g"), r.flag(f"{k}.stable", good=None),
                       r.num(f"{k}.spectral_radius", ".6f"),
                       r.num(f"{k}.relative_change", "+.3%") if r.has(f"{k}.relative_change") else "&ndash;"])
    head = (["model", "max |v|"] + (["mm"] if si else [])
            + ["2|c_1|", "stable", "largest |multiplier|", "change"])
    return table(head, rows, set(range(1, len(head))))


def _distributed_points(r: Renderer, si: bool) -> str:
    models = r.get("distributed.compared_models") or []
    rows = []
    for i, _ in enumerate(r.get("distributed.special_points") or []):
        k = f"distributed.special_points.{i}"
        row = [r.text(f"{k}.label"), r.num(f"{k}.omega.distributed", ".7f")]
        if si:
            row.append(r.num(f"{k}.rpm", ".1f"))
        for m in models:
            row += [r.num(f"{k}.omega.{m['key']}", ".7f"), r.num(f"{k}.relative_change.{m['key']}", "+.3%")]
        rows.append(row)
    if not rows:
        return ("<p>The response of the distributed rod over the study's speed band has no special "
                "points to compare.</p>")
    head = ["point", "Omega, distributed"] + (["rpm"] if si else [])
    for m in models:
        head += [f"Omega, N = {m['modes']}", "change"]
    return table(head, rows, set(range(1, len(head))))


def section_distributed(r: Renderer, figs: dict) -> str:
    """The distributed rod against the single-mode model (or a single-mode rod's slenderness)."""
    out = [failed(r, "distributed")]
    if not r.get("distributed.available"):
        return "".join(out)
    si = si_on(r)
    thr = tuple(f"distributed.thresholds.{k}" for k in ("amplitude", "speed", "damping"))
    crit = (f"The criterion: the simple model is enough when the response at the operating speed changes by "
            f"at most {r.num(thr[0], '.0%')} (with the same stability), the first flexural frequency and "
            f"every located special point by at most {r.num(thr[1], '.0%')} in Omega, and the bearing "
            f"friction adds at most {r.num(thr[2], '.0%')} to the first mode's damping.")
    if r.get("distributed.kind") == "distributed":
        out.append(
            f"<p>This study's rod is the chapter-2 distributed rod (docs/distributed.md): eta = "
            f"{r.num('distributed.eta', '.4g')}, alpha2 = {r.num('distributed.alpha2', '.4g')}, alpha3 = "
            f"{r.num('distributed.alpha3', '.4g')}, {r.num('distributed.modes', 'd')} resolved mode(s). "
            "Below, its natural frequencies against the Euler-Bernoulli rod's, its response at the "
            "operating speed against the single-mode and an N-mode Galerkin rod with the same S, xi and "
            "damping, and the special points its response located over the study's band "
            f"(Omega {r.num('distributed.band.0', '.4g')} to {r.num('distributed.band.1', '.4g')}) against "
            f"theirs. {crit}</p>")
        out.append("<h3>Natural frequencies at rest</h3>" + _distributed_frequencies(r, si))
        out.append("<h3>At the operating speed "
                   + speed(r, "distributed.operating.omega", "distributed.operating.rpm") + "</h3>"
                   + _distributed_operating(r, si))
        out.append("<h3>Special points</h3>" + _distributed_points(r, si))
    else:
        out.append(
            f"<p>This study uses the {r.text('distributed.variant')} rod equations with "
            f"{r.num('distributed.modes', 'd')} flexural mode(s), not the distributed rod. "
            "The rod's slenderness is eta = sqrt(I/A)/L = "
            f"{r.num('distributed.eta', '.4g')} and its shear flexibility alpha2 = E/(k' G) = "
            f"{r.num('distributed.alpha2', '.4g')} (assuming nu = {r.num('distributed.assumed.nu', 'g')} "
            f"and a rectangle, k' = {r.num('distributed.assumed.shear_coefficient', '.3g')}; give "
            "<code>model = &quot;distributed&quot;</code> with G or nu and shear_coefficient in the rod "
            "table for the distributed rod). The closed forms of docs/distributed.md section 4 "
            "(pinned-pinned Timoshenko rod, bar with the end mass) give:</p>"
            f"{_distributed_frequencies(r, si)}<p>{crit}</p>")
    b = "distributed.bearing"
    out.append(f"<p>First-mode damping: {r.num(f'{b}.decay_distributed', '.4g')} in the distributed rod "
               f"(mu2 + 4 mu3/pi^2), {r.num(f'{b}.decay_single_mode', '.4g')} in the single-mode equations "
               "(where the bearing friction mu3 enters only through O(xi) terms).</p>")
    reasons = r.get("distributed.reasons") or []
    if reasons:
        items = "".join(f"<li>{r.text(f'distributed.reasons.{i}')}</li>" for i, _ in enumerate(reasons))
        out.append(f'<div class="note"><b>The simple model is not enough for this rod:</b><ul>{items}</ul>'
                   "</div>")
    elif r.get("distributed.enough") is True:
        out.append('<div class="info"><b>The simple model is enough for this rod</b> by the criterion '
                   "above.</div>")
    else:
        checked = ", ".join(esc(c) for c in r.get("distributed.checked") or [])
        unchecked = ", ".join(esc(c) for c in r.get("distributed.unchecked") or [])
        advice = (' (<code>model = &quot;distributed&quot;</code> in the rod table computes them)'
                  if r.get("distributed.kind") == "single-mode" else "")
        out.append(f'<div class="note">Not decided: the parts of the criterion checked here ({checked}) '
                   f"pass, but this study does not compare the {unchecked} with the distributed rod's"
                   f"{advice}, and those move by more than the frequency does (docs/distributed.md): the "
                   "simple model is not shown to be enough.</div>")
    out.append(warnings_of(r, "distributed"))
    return "".join(out)


def _opt(r: Renderer, key: str, fmt: str, unit: str = "") -> str:
    """A number, or a dash where data.json has none (a point without a partner, no stress)."""
    return r.num(key, fmt, unit) if r.has(key) else "&ndash;"


def _dissertation_operating(r: Renderer, si: bool) -> str:
    k = "dissertation.operating"
    rows = [["max |v| = max |v_mid| / L", _opt(r, f"{k}.rod.amplitude", ".5g"),
             _opt(r, f"{k}.printed.amplitude", ".5g"),
             _opt(r, f"{k}.difference.amplitude_percent", "+.3g", "%")]]
    if si:
        rows.append(["max |v_mid| [mm]", _opt(r, f"{k}.rod.amplitude_mm", ".4g"),
                     _opt(r, f"{k}.printed.amplitude_mm", ".4g"),
                     _opt(r, f"{k}.difference.amplitude_mm", "+.3g", "mm")])
    if r.has(f"{k}.rod.stress") and r.has(f"{k}.printed.stress"):
        rows.append(["bending stress [MPa]", r.num(f"{k}.rod.stress.bending_mpa", ".4g"),
                     r.num(f"{k}.printed.stress.bending_mpa", ".4g"),
                     _opt(r, f"{k}.difference.bending_percent", "+.3g", "%")])
        # a model without an axial force has no combined stress to set beside the other's
        rows.append(["bending + axial stress [MPa]"]
                    + [r.num(f"{k}.{side}.stress.combined_mpa", ".4g") if r.get(f"{k}.{side}.stress.axial")
                       else "no axial force in this model" for side in ("rod", "printed")]
                    + [_opt(r, f"{k}.difference.combined_percent", "+.3g", "%")])
    rows += [["periodic response", r.flag(f"{k}.rod.stable", "stable", "UNSTABLE"),
              r.flag(f"{k}.printed.stable", "stable", "UNSTABLE"), ""],
             ["largest |Floquet multiplier|", r.num(f"{k}.rod.spectral_radius", ".4f"),
              r.num(f"{k}.printed.spectral_radius", ".4f"), ""]]
    for side in ("rod", "printed"):
        if r.get(f"{k}.{side}.beyond_validity"):
            rows[0][1 if side == "rod" else 2] += beyond(r, f"{k}.{side}.beyond_validity")
    return table(["", "the rod", "eq. (4.21) printed", "printed &minus; rod"], rows, {1, 2, 3})


def _dissertation_points(r: Renderer, si: bool) -> str:
    rows = []
    unit = "rpm" if si else "Omega"
    for i, _ in enumerate(r.get("dissertation.special_points") or []):
        k = f"dissertation.special_points.{i}"
        row = [r.text(f"{k}.rod.label"), r.num(f"{k}.rod.omega", ".6f")]
        row += [r.num(f"{k}.rod.rpm", ".0f")] if si else []
        if r.has(f"{k}.printed"):
            row += [r.text(f"{k}.printed.label"), r.num(f"{k}.printed.omega", ".6f")]
            row += [r.num(f"{k}.printed.rpm", ".0f")] if si else []
            row += [r.num(f"{k}.difference.rpm", "+.0f") if si else r.num(f"{k}.difference.omega", "+.5f"),
                    r.num(f"{k}.difference.percent", "+.3g", "%")]
        else:
            row += ["none of its kind near it", ""] + ([""] if si else []) + ["", ""]
        rows.append(row)
    for i, _ in enumerate(r.get("dissertation.printed_only") or []):
        k = f"dissertation.printed_only.{i}"
        rows.append(["none of its kind near it", ""] + ([""] if si else [])
                    + [r.text(f"{k}.label"), r.num(f"{k}.omega", ".6f")]
                    + ([r.num(f"{k}.rpm", ".0f")] if si else []) + ["", ""])
    if not rows:
        return "<p>Neither response has a special point in the studied range.</p>"
    head = (["the rod", "Omega"] + (["rpm"] if si else []) + ["eq. (4.21) printed", "Omega"]
            + (["rpm"] if si else []) + [f"printed &minus; rod [{unit}]", "in %"])
    return table(head, rows, set(range(len(head))) - {0, 3 if si else 2})


def _dissertation_interval(r: Renderer, si: bool) -> str:
    k = "dissertation.instability"
    if not r.has(k):
        note = r.text("dissertation.instability_note") if r.has("dissertation.instability_note") else ""
        return f"<p>Not compared: {note}.</p>" if note else ""
    rows = []
    for end, what in (("pd1", "lower end (PD1)"), ("pd2", "upper end (PD2)")):
        cells = [esc(what)]
        for side in ("rod", "printed"):
            key = f"{k}.{side}.{end}"
            if r.has(key):
                cells.append(speed(r, f"{key}.omega", f"{key}.rpm", fmt=".6f"))
            else:
                b = next((j for j, x in enumerate(r.get(f"{k}.{side}.bounds") or [])
                          if x["end"] == end.upper()), None)
                bk = f"{k}.{side}.bounds.{b}"
                cells.append("not found" if b is None else
                             speed(r, f"{bk}.omega", f"{bk}.rpm", r.get(f"{bk}.relation"), fmt=".6f"))
        d = f"{k}.difference.{end}"
        cells.append((_opt(r, f"{d}.rpm", "+.0f", "rpm") if si else _opt(r, f"{d}.omega", "+.5f"))
                     + " / " + _opt(r, f"{d}.percent", "+.3g", "%") if r.has(f"{d}.percent") else "&ndash;")
        rows.append(cells)
    w = f"{k}.difference.width"

    def width(side: str) -> str:
        # an interval with an end beyond the search range has a lower bound for its width
        rel = "&ge; " if r.get(f"{k}.{side}.status") == "bound" else ""
        if not r.has(f"{k}.{side}.width"):
            return f"none ({r.text(f'{k}.{side}.status')})"
        omega = f"Omega {rel}{r.num(f'{k}.{side}.width', '.6f')}"
        return f"{rel}{r.num(f'{k}.{side}.width_rpm', '.0f', 'rpm')} ({omega})" if si else omega

    rows.append(["width PD2 &minus; PD1", width("rod"), width("printed"),
                 (_opt(r, f"{w}.rpm", "+.0f", "rpm") if si else _opt(r, f"{w}.omega", "+.5f"))
                 + " / " + _opt(r, f"{w}.percent", "+.3g", "%") if r.has(f"{w}.percent") else "&ndash;"])
    return table(["", "the rod", "eq. (4.21) printed", "printed &minus; rod"], rows, {1, 2, 3})


def section_dissertation(r: Renderer, figs: dict) -> str:
    """The dissertation's printed single-mode equation (4.21) against the rod the report analyses."""
    k = "dissertation"
    if not r.has(k):
        return ""
    if r.get(f"{k}.same"):
        return f"<p>No comparison: {r.text(k + '.note')}.</p>"
    if not r.get(f"{k}.available"):
        return failed(r, k)
    si = si_on(r)
    modes = r.get(f"{k}.rod.modes")
    out = [
        f"<p>The dissertation's equation (4.21) as printed (<code>variant=&quot;printed&quot;</code>: one "
        f"mode, this rod's S = {r.num(k + '.printed.design.S', '.5g')}, "
        f"xi = {r.num(k + '.printed.design.xi', '.5g')}, mu2 = {r.num(k + '.printed.design.mu2', '.5g')}, "
        f"mu3 = {r.num(k + '.printed.design.mu3', '.4g')}, mu4 = {r.num(k + '.printed.design.mu4', '.4g')}) "
        f"over the same speeds, beside the rod this report analyses, {r.text(k + '.rod.name')} with "
        f"{r.num(k + '.rod.modes', 'd')} mode{'s' if modes != 1 else ''} (every other section is about "
        "the rod): what a design read off the dissertation's equation gets wrong for this rod. Differences "
        "are the printed equation's value minus the rod's, in per cent of the rod's; docs/exact.md says "
        "where the two forms part.</p>"]
    left = r.get(f"{k}.left_out") or []
    if left:
        items = "; ".join(r.text(f"{k}.left_out.{i}") for i, _ in enumerate(left))
        out.append(f'<div class="note">The printed equation leaves out what this rod has: {items}. Its '
                   "numbers below are without them, the rod's with them.</div>")
    out.append(f"<h3>At {_judged(r)} {speed(r, k + '.operating.omega', k + '.operating.rpm')}</h3>"
               + _dissertation_operating(r, si))
    p = f"{k}.response.peak"
    out.append("<p>The largest response over the studied range: the rod's "
               + (r.num(f"{p}.rod.amplitude_mm", ".4g", "mm") if si else r.num(f"{p}.rod.amplitude", ".5g"))
               + beyond(r, f"{p}.rod.beyond_validity")
               + f" at {speed(r, p + '.rod.omega', p + '.rod.rpm', fmt='.4g')}, the printed equation's "
               + (r.num(f"{p}.printed.amplitude_mm", ".4g", "mm") if si
                  else r.num(f"{p}.printed.amplitude", ".5g"))
               + beyond(r, f"{p}.printed.beyond_validity")
               + f" at {speed(r, p + '.printed.omega', p + '.printed.rpm', fmt='.4g')} "
               f"({_opt(r, p + '.amplitude_percent', '+.3g', '%')}).</p>")
    rng = " to ".join(speed(r, f"{k}.response.omega_range.{i}", f"{k}.response.rpm_range.{i}", fmt=".4g")
                      for i in (0, 1))
    out.append(f"<h3>Special points from {rng}</h3><p>Each fold (LP), period doubling (PD) and "
               "Neimark-Sacker point (NS) of the rod's response beside the same point of the printed "
               "equation's (points of one kind paired in their order along the branches when both have "
               "as many, else the nearest within 10 % in speed).</p>" + _dissertation_points(r, si))
    iv = _dissertation_interval(r, si)
    if iv:
        out.append("<h3>Principal parametric instability interval</h3>" + iv)
    cap = ("<b>The dissertation's equation against the rod.</b> The frequency response of the rod this "
           "report analyses (thin blue line) and of eq. (4.21) as printed with the same S, xi and damping "
           "(wide orange band: where the two agree the blue line runs inside it), over the studied range; "
           f"dashed where unstable; the dotted line is {_judged(r)}.")
    out.append(fig(r, figs, "dissertation", cap, "the dissertation's equation against the rod"))
    out.append(warnings_of(r, k))
    return "".join(out)


def section_mms(r: Renderer, figs: dict) -> str:
    out = [failed(r, "mms")]
    if not r.get("mms.available"):
        out.append(
            '<div class="note">No multiple-scales (MMS) comparison for this rod: '
            f"{r.text('mms.note')}. The numerical results above do not depend on it.</div>"
        )
        return "".join(out)
    si = si_on(r)
    rows, outside = [], []
    for i, c in enumerate(r.get("mms.comparison") or []):
        k = f"mms.comparison.{i}"
        if c.get("valid") is False:
            outside.append(f"{r.text(k + '.mms_label')} at Omega = {r.num(k + '.omega_mms', '.4g')} "
                           f"(its formula holds for Omega {r.num(k + '.window.0', '.4g')} to "
                           f"{r.num(k + '.window.1', '.4g')})")
            continue
        rows.append(
            [
                r.text(f"{k}.kind"),
                r.text(f"{k}.label"),
                r.num(f"{k}.omega_numerics", ".6f"),
                r.text(f"{k}.mms_label"),
                r.num(f"{k}.omega_mms", ".6f"),
                r.num(f"{k}.difference", "+.2e"),
                r.num(f"{k}.relative_difference", "+.2%"),
            ]
            + ([r.num(f"{k}.rpm_numerics", ".1f"), r.num(f"{k}.rpm_mms", ".1f")] if si else [])
        )
    head = ["kind", "numerics", "Omega (numerics)", "MMS", "Omega (MMS)", "MMS - numerics", "relative"] + (
        ["rpm (numerics)", "rpm (MMS)"] if si else []
    )
    out.append(
        "<p>Each special point of the numerical response is paired with the nearest MMS prediction of "
        "the same kind (chapter 4 of the dissertation) inside the neighbourhood of the prediction's "
        "resonance (Omega within 25 % of 1 for the primary folds, of 2 for the parametric PDs, of 1/3 "
        "for the superharmonic's folds), where its formula holds. The numerics are the reference; the MMS is "
        "a small-amplitude, weakly-nonlinear, small-xi approximation, and its errors here are errors "
        "of that approximation (docs/mms.md).</p>"
    )
    out.append(warnings_of(r, "mms"))
    out.append(table(head, rows, {2, 4, 5, 6, 7, 8}) if rows else "<p>No MMS special points.</p>")
    if outside:
        out.append('<div class="note">MMS special points outside their formula\'s validity, compared with '
                   "nothing: " + "; ".join(outside) + ".</div>")
    if r.get("mms.note"):
        out.append(f'<div class="note">{r.text("mms.note")}</div>')
    cap = (
        "<b>Multiple scales against numerics.</b> The numerical frequency response (max |v|, blue) with the "
        "MMS special points (crosses, or dotted lines where the MMS gives no amplitude) and the MMS "
        "curves, one colour per harmonic (each is the amplitude of that harmonic of the response, not max "
        "|v|; dashed where the MMS predicts it unstable)."
    )
    out.append(fig(r, figs, "mms", cap, "MMS against numerics"))
    return "".join(out)


# ---------------------------------------------------------------------------
# optimization and comparison
# ---------------------------------------------------------------------------


def _local_minima(r: Renderer, p: str) -> str:
    mins = r.get(f"{p}.local_minima") or []
    if not mins:
        return ""
    names = list((mins[0].get("variables") or {}).keys())
    rows = []
    for i, m in enumerate(mins):
        k = f"{p}.local_minima.{i}"
        flat = "; ".join(f"<code>{esc(n)}</code> {r.num(f'{k}.spread.{n}.0', '.4g')} to "
                         f"{r.num(f'{k}.spread.{n}.1', '.4g')}" for n in m.get("inactive") or [])
        rows.append(
            [r.num(f"{k}.variables.{n}", ".6g") for n in names]
            + [r.num(f"{k}.objective", ".6g"), r.num(f"{k}.starts", "d"), flat or "&ndash;"]
        )
    return (
        "<h3>Local minima found</h3><p>The search ran a local SCP from each start (a grid of the box, "
        "its centre, the base design and the multiple-scales suggestions); these are the distinct "
        "feasible end points, best first. End points of one objective value that differ only in "
        "variables the objective does not depend on are one flat minimum: the last column names those "
        "variables and the range their end points span (the variables given are one of them).</p>"
        + table(
            [f"<code>{esc(n)}</code>" for n in names]
            + ["objective", "starts ending here", "flat in (the objective does not depend on)"],
            rows,
            set(range(len(names) + 2)),
        )
    )


def _si_optimum(r: Renderer, p: str) -> str:
    if not r.has(f"{p}.si"):
        return ""
    q = [
        ("m_slider_g", "slider mass", "g", ".4g"),
        ("r_mm", "crank radius", "mm", ".4g"),
        ("mu_c", "Kelvin-Voigt damping coefficient", "Pa s", ".4g"),
        ("mu_b", "bearing friction", "N m s", ".4g"),
        ("mu_s", "slider friction", "N s/m", ".4g"),
    ]
    rows = [
        [
            esc(t),
            r.num(f"{p}.start_si.{k}", f) if r.has(f"{p}.start_si") else "&ndash;",
            r.num(f"{p}.si.{k}", f),
            esc(u),
        ]
        for k, t, u, f in q
    ]
    return (
        "<h3>The optimum as hardware</h3>"
        + table(["quantity", "start", "optimum", "unit"], rows, {1, 2})
        + hardware(r, f"{p}.hardware")
    )


def _certificate(r: Renderer, figs: dict, c: str) -> str:
    out = ["<h3>Stability certificate</h3>"]
    if not r.has(c):
        out.append(
            '<div class="note">No stability certificate: the problem has no floquet_margin band.</div>'
        )
        return "".join(out)
    band = ""
    if r.has(c + ".omega"):
        band = f" over the band Omega = {r.num(c + '.omega.0', 'g')} to {r.num(c + '.omega.1', 'g')}"
        if r.has(c + ".rpm"):
            band += f" ({r.num(c + '.rpm.0', '.0f')} to {r.num(c + '.rpm.1', '.0f')} rpm)"
    out.append(
        f"<p>Certificate ({r.text(c + '.type')}){band}: "
        f"{r.flag(c + '.certified', 'CERTIFIED', 'NOT CERTIFIED')}; "
        f"{r.num(c + '.n_samples', 'd')} sampled monodromy matrices, largest certified bound "
        f"rho = {r.num(c + '.max_rho', '.6f')} against the required rho_max = "
        f"{r.num(c + '.rho_max', 'g')}.</p>"
    )
    if r.get(c + ".operating_inside") is not None:
        inside = r.get(c + ".operating_inside")
        out.append(
            f'<p class="{"ok" if inside else "bad"}">The operating speed '
            f"{speed(r, c + '.operating_omega', c + '.operating_rpm')} is "
            + (
                "inside the certified band."
                if inside
                else "OUTSIDE the certified band: the certificate says nothing about it."
            )
            + "</p>"
        )
    out.append(f'<div class="claim">{r.text(c + ".claim")}</div>')
    reasons = r.get(c + ".reasons") or []
    if reasons:
        out.append(
            "<ul>"
            + "".join(f"<li>{r.text(f'{c}.reasons.{i}')}</li>" for i, _ in enumerate(reasons))
            + "</ul>"
        )
    cap = (
        "<b>Stability certificate.</b> The largest Floquet multiplier modulus along the continued branch "
        "over the certified band (line) and the bound rho_i certified at each sample by a Lyapunov "
        "matrix P_i (triangles), against the required rho_max (dashed); the operating speed is the "
        "vertical line."
    )
    out.append(fig(r, figs, "certificate", cap, "stability certificate"))
    return "".join(out)


def optimization_body(r: Renderer, figs: dict, p: str = "optimization") -> str:
    out = [failed(r, p), warnings_of(r, p)]
    if not r.has(f"{p}.variables"):
        return "".join(out)
    ok = r.get(f"{p}.success")
    out.append(
        f"<p>Problem <b>{r.text(p + '.name')}</b>: minimize {r.text(p + '.objective_type')} by "
        f"{r.text(p + '.method')} over the variables below, subject to "
        f"{r.num(p + '.n_constraints', 'd')} constraint samples (g &ge; 0). Result: "
        f"{r.flag(p + '.success', 'success', 'no success')} after {r.num(p + '.iterations', 'd')} "
        f"iterations; {r.text(p + '.message')}.</p>"
    )
    b = f"{p}.bounded"
    if r.has(b):
        out.append(
            f"<p>For the distributed rod the optimization is one SCP run from the study's design, at most "
            f"{r.num(b + '.max_iter', 'd')} iterations"
            + (": it stopped at that limit." if r.get(b + ".at_limit") else ".")
            + "</p>"
        )
    if not ok:
        out.append(
            '<div class="fail">The optimizer did not find a converged feasible design; the design '
            "shown is the best it reached.</div>"
        )
    rows = []
    for i, _ in enumerate(r.get(f"{p}.variables")):
        k = f"{p}.variables.{i}"
        rows.append(
            [
                f"<code>{r.text(k + '.name')}</code>",
                r.num(k + ".lower", ".4g"),
                r.num(k + ".upper", ".4g"),
                r.num(k + ".start", ".6g"),
                r.num(k + ".optimum", ".6g"),
                r.flag(k + ".at_bound", "at a bound", "interior", good=None),
            ]
        )
    out.append(table(["variable", "lower", "upper", "start", "optimum", ""], rows, {1, 2, 3, 4}))
    out.append(
        f"<p>Objective: {r.num(p + '.objective_start', '.6g')} at the start, "
        f"{r.num(p + '.objective', '.6g')} at the optimum; largest normalized constraint violation "
        f"{r.num(p + '.max_violation', '.2e')}; {r.num(p + '.n_satisfied', 'd')} of "
        f"{r.num(p + '.n_constraints', 'd')} constraint samples satisfied. Wall time "
        f"{r.num(p + '.timings.total', '.2f')} s.</p>"
    )
    out.append(_si_optimum(r, p))
    out.append(_local_minima(r, p))
    rows = [
        [r.text(f"{p}.tightest.{i}.constraint"), r.num(f"{p}.tightest.{i}.value", ".4e")]
        for i, _ in enumerate(r.get(f"{p}.tightest") or [])
    ]
    if rows:
        out.append(
            "<h3>Tightest constraints at the optimum</h3>"
            + table(["constraint", "g (>= 0 holds)"], rows, {1})
        )
    rows = [
        [
            r.text(f"{p}.constraints.{i}.constraint"),
            r.num(f"{p}.constraints.{i}.value", ".4e"),
            r.flag(f"{p}.constraints.{i}.satisfied"),
        ]
        for i, _ in enumerate(r.get(f"{p}.constraints") or [])
    ]
    if rows:
        out.append(
            "<details><summary>All constraint samples</summary>"
            + table(["constraint", "g", "satisfied"], rows, {1})
            + "</details>"
        )
    if r.has(f"{p}.response_after"):
        rows = sp_rows(r, f"{p}.response_after.special_points", si_on(r), stress=False)
        head, right = sp_head(si_on(r), False)
        out.append(
            "<h3>Special points of the optimized design</h3>"
            + (table(head, rows, right) if rows else "<p>None in the range.</p>")
        )
    both = "optimization" in figs and r.has(f"{p}.response_after")
    cap = (
        "<b>Optimization.</b> The objective per iteration (with the largest constraint violation, red, "
        "where non-zero)"
        + (
            ", and the frequency response near the parametric resonance before (grey) and after (green)."
            if both
            else "."
        )
    )
    out.append(fig(r, figs, "optimization", cap, "optimization history"))
    if r.get(b + ".uncertified_band"):
        out.append(
            '<h3>Stability certificate</h3><div class="note">No stability certificate: the Lyapunov SDP '
            "of the floquet_margin band is not computed for the distributed rod (it grows like n^6 in the "
            f"rod's {r.num(b + '.states', 'd')} states; <code>cs.optimize(problem, certify=True)</code> "
            "computes it). The band is checked at its sampled speeds only (the constraint samples "
            "above).</div>"
        )
    else:
        out.append(_certificate(r, figs, f"{p}.certificate"))
    return "".join(out)


def section_optimization(r: Renderer, figs: dict) -> str:
    if not isinstance(r.get("optimization"), dict):
        return "<p>No optimization in this study.</p>"
    return optimization_body(r, figs)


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


def section_provenance(r: Renderer, prefix: str = "provenance") -> str:
    p = prefix
    v = r.get(f"{p}.versions") or {}
    rows = [[esc(k), r.text(f"{p}.versions.{k}")] for k in v]
    rows += [
        ["git commit", r.text(f"{p}.git_commit")],
        ["platform", r.text(f"{p}.platform")],
        ["CPUs", r.num(f"{p}.cpu_count", "d")],
        ["started", r.text(f"{p}.started")],
        ["command", f'<span class="mono">{r.text(f"{p}.command")}</span>'],
        ["source", r.text(f"{p}.source")],
        ["reduced (quick) run", r.flag(f"{p}.quick", good=None)],
    ]
    out = [table(["item", "value"], rows)]
    t = r.get(f"{p}.timings") or {}
    if t:
        rows = [[esc(k), r.num(f"{p}.timings.{k}", ".3f")] for k in t]
        out.append("<h3>Timings [s]</h3>" + table(["step", "wall time"], rows, {1}))
    for name in ("collocation", "continuation"):
        o = r.get(f"{p}.options.{name}") or {}
        if o:
            rows = [[f"<code>{esc(k)}</code>", value(r, f"{p}.options.{name}.{k}")] for k in o]
            out.append(
                f"<details><summary>{esc(name)} options (defaults used)</summary>"
                + table(["option", "value"], rows)
                + "</details>"
            )
    return "".join(out)


def value(r: Renderer, key: str) -> str:
    v = r.get(key)
    if isinstance(v, bool):
        return r.flag(key, "true", "false", good=None)
    if isinstance(v, (int, float)):
        return r.num(key, "d" if isinstance(v, int) else ".6g")
    if isinstance(v, list):
        return ", ".join(value(r, f"{key}.{i}") for i in range(len(v)))
    return r.text(key)


#: The sections of a study page in order: (anchor, title, renderer).  A section whose
#: renderer returns "" is left out.  :func:`register_section` adds one.
SECTIONS: list[tuple[str, str, Callable[[Renderer, dict], str]]] = [
    ("verdict", "Verdict", section_verdict),
    ("design", "Design", section_design),
    ("comparison", "Start and optimum", section_comparison),
    ("response", "Frequency response", section_response),
    ("operating", "Operating speed", section_operating),
    ("instability", "Parametric instability", section_instability),
    ("superharmonics", "Superharmonics", section_superharmonic),
    ("modal", "Modes and Campbell diagram", section_modal),
    ("distributed", "Distributed rod vs the single-mode model", section_distributed),
    ("dissertation", "The dissertation's equation against the rod", section_dissertation),
    ("mms", "MMS vs numerics", section_mms),
    ("optimization", "Optimization", section_optimization),
    ("provenance", "Provenance", lambda r, figs: section_provenance(r)),
]


def register_section(
    anchor: str, title: str, renderer: Callable[[Renderer, dict], str], after: str | None = None
) -> None:
    """Add a section to the study page (after the section ``after``, or before Provenance).

    Parameters
    ----------
    anchor : str
        The section's id (and its key in data.json, by convention).
    title : str
    renderer : callable
        ``renderer(r, figs) -> str`` (see the module docstring).
    after : str, optional
    """
    names = [a for a, _, _ in SECTIONS]
    if anchor in names:
        SECTIONS[names.index(anchor)] = (anchor, title, renderer)
        return
    i = names.index(after) + 1 if after in names else names.index("provenance")
    SECTIONS.insert(i, (anchor, title, renderer))
