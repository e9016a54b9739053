"""The verdict: the margins to the nearest instabilities, the speeds studied and to avoid, the advice.

A renderer of :data:`cranksynth.report.sections.SECTIONS` (see that package).
"""

from __future__ import annotations

from cranksynth.report._html import Renderer, esc, table
from cranksynth.report.sections.common import beyond, failed, hardware, judged, si_on, speed


def _margin_row(r: Renderer, k: str, title: str, far: tuple[str, ...] = ()) -> list[str]:
    if not r.has(k):
        return [esc(title), "none in the studied range" + _far_resonances(r, far), "", "", ""]
    side = r.get(f"{k}.side")
    where = {"inside": f"{judged(r)} is inside", "above": "above", "below": "below"}[side]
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
        f"<p><b>Run-up and coast-down.</b> A fold region lies below {judged(r)}: between its folds "
        "two stable responses coexist and the one the rod takes depends on the history. Pass through it "
        "quickly (the amplitudes on the page are steady states; a fast sweep does not reach them) and "
        "expect a jump:</p><ul>" + "".join(items) + "</ul>"
    )


def gas_load_text(r: Renderer, k: str) -> str:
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
    out = [head, gas_load_text(r, "verdict.stress"), _range_text(r)]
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
            f'<div class="fail">The amplitude at {judged(r)} exceeds the validity bound of the '
            f"model, max |v| / L = {r.num('verdict.stress.validity', 'g')}: the numbers describe a "
            "rod that resonates badly, not a prediction.</div>"
        )
    rows = [
        _margin_row(r, "verdict.nearest.fold_region", "nearest fold region (jump)", ("primary",)),
        _margin_row(r, "verdict.nearest.instability", "nearest instability interval", ("parametric",)),
        _margin_row(r, "verdict.nearest.superharmonic", "nearest superharmonic peak",
                    ("superharmonic_3", "superharmonic_2")),
    ]
    of = judged(r)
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
            f"<p>Buckling: the largest compressive axial force at {judged(r)} is "
            f"{r.num('verdict.stress.compression_force', '.4g')}&nbsp;N, "
            f"{r.num('verdict.stress.euler_ratio', '.3g')} of the Euler load "
            f"{r.num('verdict.stress.euler_load', '.4g')}&nbsp;N (docs/strength.md).</p>"
        )
    return "".join(out)
