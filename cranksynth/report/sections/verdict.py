"""The verdict: the margins to the nearest instabilities, the speeds studied and to avoid, the advice.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import esc, flag, has, num, table, text, val
from cranksynth.report.data import Margin, ReportData, Stress
from cranksynth.report.sections.common import beyond, failed, hardware, judged, si_on, speed


def _margin_row(d: ReportData, m: Margin | None, title: str, far: tuple[str, ...] = ()) -> list[str]:
    if m is None:
        return [esc(title), "none in the studied range" + _far_resonances(d, far), "", "", ""]
    where = {"inside": f"{judged(d)} is inside", "above": "above", "below": "below"}[val(m.side)]
    edge = speed(d, m.edge_omega, m.edge_rpm)
    margin = num(m.margin_rpm, "+.0f", "rpm") if si_on(d) else num(m.margin_omega, "+.4f")
    bound = " (a bound: the region runs past the computed range)" if val(m.bound) else ""
    return [
        esc(title),
        f"{text(m.label)}, {where}",
        edge,
        margin,
        num(m.margin_percent, "+.1f", "%") + bound,
    ]


def _far_resonances(d: ReportData, keys: tuple[str, ...]) -> str:
    """ "; the primary resonance, 55000 rpm, is far above the operating speed (16 times)" for
    those of the resonances ``keys`` that the studied range does not cover."""
    parts = []
    rng = d.range
    for res in rng.resonances or ():
        if res.key.value in keys and not res.studied.value and res.side.value == "above" \
                and val(rng.operating_given, True):
            at = speed(d, res.omega, res.rpm, fmt=".4g")
            parts.append(f"the {text(res.name)} at {at} is far above the operating speed "
                         f"({num(res.ratio, '.3g')} times)")
    return ("; " + "; ".join(parts)) if parts else ""


def _range_text(d: ReportData) -> str:
    """The studied range in rpm and why it is that range."""
    g = d.range
    if not g.given:
        return ""
    rpm = g.rpm or ()
    rng = " to ".join(speed(d, g.omega[i], rpm[i] if i < len(rpm) else None, fmt=".4g") for i in (0, 1))
    if val(g.centred):
        why = (f"the operating speed's neighbourhood ({num(g.neighbourhood[0], 'g')} to "
               f"{num(g.neighbourhood[1], 'g')} times it) and every resonance below it or at most "
               f"{num(g.factor, 'g')} times above it, with a margin on each side (the rod's first "
               f"natural frequency at rest is Omega = {num(g.first_frequency, '.6g')})")
    elif not val(g.operating_given, True):
        why = "no operating speed was given (the notes say which range and why)"
    else:
        why = "the range the study gives (response.omega)"
    studied, far = [], []
    for res in g.resonances or ():
        item = f"the {text(res.name)} at {speed(d, res.omega, res.rpm, fmt='.4g')}"
        if val(g.operating_given, True):
            item += f" ({num(res.ratio, '.3g')} times the operating speed)"
        (studied if res.studied.value else far).append(item)
    out = f"<p><b>Speeds studied:</b> {rng}, {why}."
    if studied:
        out += " In it: " + "; ".join(studied) + "."
    if far:
        out += (" Not studied, far " + ("above" if val(g.centred) else "outside") + ": "
                + "; ".join(far) + ".")
    vf = d.response.validity_from
    if vf is not None:
        out += (f" The response exceeds the model's validity bound (max |v| / L = "
                f"{num(d.design.validity, 'g')}) from "
                f"{speed(d, vf.omega, vf.rpm, fmt='.4g')} up: "
                "the numbers beyond it describe a rod that resonates badly, not a prediction.")
    return out + "</p>"


def _avoid_rows(d: ReportData) -> list[list[str]]:
    rows = []
    for a in d.speeds_to_avoid.rows or ():
        lo = speed(d, a.omega_from, a.rpm_from, val(a.relation_from))
        hi = speed(d, a.omega_to, a.rpm_to, val(a.relation_to))
        single = val(a.omega_from) == val(a.omega_to)
        rows.append([lo if single else f"{lo} to {hi}", text(a.label), text(a.what)])
    return rows


def _advice(d: ReportData) -> str:
    items = []
    si = si_on(d)
    stress = "" if not si else " mm"       # the unit of the amplitudes
    for advice in d.verdict.runup_advice or ():
        for j in advice.jumps or ():
            amp = (num(j.amplitude_mm, ".3g") if si else num(j.amplitude, ".3g")) + stress
            to = num(j.to_amplitude_mm, ".3g") if si else num(j.to_amplitude, ".3g")
            items.append(
                f"<li>on {text(j.sweep)} the response reaches the fold "
                f"{text(j.at)} at {speed(d, j.omega, j.rpm)} with {amp} and "
                f"jumps to the other stable response, {to}{stress}"
                + beyond(j.beyond_validity) + "</li>"
            )
    if not items:
        return ""
    return (
        f"<p><b>Run-up and coast-down.</b> A fold region lies below {judged(d)}: between its folds "
        "two stable responses coexist and the one the rod takes depends on the history. Pass through it "
        "quickly (the amplitudes on the page are steady states; a fast sweep does not reach them) and "
        "expect a jump:</p><ul>" + "".join(items) + "</ul>"
    )


def gas_load_text(s: Stress | None) -> str:
    """The slider force's paragraph of a stress section ``s`` (empty without a slider force):
    the peaks under gas plus inertia load, each with its crank angle, and the buckling ratio."""
    if s is None or not has(s.buckling_ratio):
        return ""
    return (
        f"<p><b>Gas plus inertia load.</b> The slider force peaks at "
        f"{num(s.gas_force_max, '.4g')}&nbsp;N at a crank angle of "
        f"{num(s.gas_force_crank_deg, '.1f')}&nbsp;deg. At the operating speed the combined "
        f"(bending + axial) stress peaks at {num(s.combined_mpa, '.4g')}&nbsp;MPa at "
        f"{num(s.combined_crank_deg, '.1f')}&nbsp;deg, the bending stress at "
        f"{num(s.bending_mpa, '.4g')}&nbsp;MPa at {num(s.bending_crank_deg, '.1f')}&nbsp;deg, "
        f"and the compressive force at {num(s.compression_force, '.4g')}&nbsp;N at "
        f"{num(s.compression_crank_deg, '.1f')}&nbsp;deg: "
        f"{num(s.buckling_ratio, '.3g')} of the rod's static buckling load "
        f"{num(s.buckling_load, '.4g')}&nbsp;N (Engesser's, the Euler load with the shear "
        f"correction; docs/slider-force.md). Crank angles are Omega t, 0&nbsp;deg with the crank pin "
        f"on the slider's side of the crank axis.</p>"
    )


def section_verdict(d: ReportData, figs: dict) -> str:
    v = d.verdict
    if not val(v.available):
        return failed(v) or "<p>No verdict: the operating-speed section failed.</p>"
    status = val(v.status)
    cls = {"ok": "ok", "caution": "warn", "not ok": "bad"}[status]
    si = si_on(d)
    head = (
        f'<p class="verdict"><span class="{cls}" data-key="{v.status.key}" data-fmt="str">'
        f"{esc(status)}</span> at "
        + (f"the operating speed {speed(d, v.omega, v.rpm)}: "
           if val(v.operating_given, True) else
           f"{speed(d, v.omega, v.rpm)}, the middle of the studied range (no operating "
           "speed was given): ")
        + f"the periodic response is {flag(v.stable, 'stable', 'UNSTABLE')}, "
        + (
            f"{num(v.amplitude_mm, '.3g')}&nbsp;mm at mid-span"
            if si
            else f"max |v| = {num(v.amplitude, '.4g')}"
        )
    )
    s = v.stress
    if s is not None:
        head += (
            f", a bending stress of {num(s.bending_mpa, '.4g')}&nbsp;MPa "
            f"({num(s.combined_mpa, '.4g')}&nbsp;MPa with the axial stress)"
        )
        if has(s.safety_factor):
            head += (
                f", safety factor {num(s.safety_factor, '.3g')} against "
                f"{num(s.allowable_mpa, '.4g')}&nbsp;MPa"
            )
    head += ".</p>"
    out = [head, gas_load_text(s), _range_text(d)]
    for key, items in (("reasons", v.reasons), ("cautions", v.cautions)):
        if items:
            out.append(
                f'<ul class="{"bad" if key == "reasons" else "warn"}">'
                + "".join(f"<li>{text(t)}</li>" for t in items)
                + "</ul>"
            )
    if s is not None and not val(s.valid):
        out.append(
            f'<div class="fail">The amplitude at {judged(d)} exceeds the validity bound of the '
            f"model, max |v| / L = {num(s.validity, 'g')}: the numbers describe a "
            "rod that resonates badly, not a prediction.</div>"
        )
    near = v.nearest
    rows = [
        _margin_row(d, near and near.fold_region, "nearest fold region (jump)", ("primary",)),
        _margin_row(d, near and near.instability, "nearest instability interval", ("parametric",)),
        _margin_row(d, near and near.superharmonic, "nearest superharmonic peak",
                    ("superharmonic_3", "superharmonic_2")),
    ]
    of = judged(d)
    out.append(
        f"<h3>Margins of {of}</h3>"
        + table(["to the", "which", "its nearest end", "margin", f"of {of}"], rows, {3, 4})
    )
    rows = _avoid_rows(d)
    thr = num(d.speeds_to_avoid.threshold, "g")
    out.append(
        "<h3>Speeds to avoid</h3>"
        + (table(["speed", "from", "what happens"], rows) if rows else "<p>None in the studied range.</p>")
        + f'<p class="small">From the located folds and period doublings of the response, the '
        f"principal parametric instability interval, and the superharmonic peaks of the run-up sweep "
        f"whose harmonic is at least {thr} of the first harmonic at that speed.</p>"
    )
    out.append(_advice(d))
    out.append(hardware(d.design.hardware))
    if s is not None and has(s.euler_ratio) and not has(s.buckling_ratio):
        out.append(
            f"<p>Buckling: the largest compressive axial force at {judged(d)} is "
            f"{num(s.compression_force, '.4g')}&nbsp;N, "
            f"{num(s.euler_ratio, '.3g')} of the Euler load "
            f"{num(s.euler_load, '.4g')}&nbsp;N (docs/strength.md).</p>"
        )
    return "".join(out)
