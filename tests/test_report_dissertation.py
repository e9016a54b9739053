"""The report's section "the dissertation's equation against the rod".

The study runs only the sections this one reads (design, response, operating speed,
instability interval, the section itself, the verdict), so the numbers are the report's
own and the test stays short.  Each number of the section is checked against a direct API
computation of both models (``cs.periodic_orbit``, ``cs.frequency_response``,
``cs.instability_width``, ``cs.peak_stress`` of the exact rod and of eq. (4.21) as printed),
the printed equation's special points also against the tight-tolerance shooting values of
Table 6.1 case 5 (DESIGN.md section 2a), and every rpm against omega_1t = sqrt(E I pi^4 /
(rho A L^4)) of the SI rod.
"""

from __future__ import annotations

import importlib
import math
import re
from html.parser import HTMLParser

import numpy as np
import pytest

import cranksynth as cs
from cranksynth.report import sections
from cranksynth.report.data import from_data
from cranksynth.study import DEFAULT_STUDY, plain, run_study, runner
from cranksynth.study.dissertation import left_out, printed_form

#: The sections the dissertation's section reads, and itself.
KEEP = ("design", "response", "operating", "instability", "dissertation", "verdict")

#: Table 6.1 case 5 (S 0.5, xi 0.01, mu2 0.02) of eq. (4.21) as printed, Omega 0.3 to 3.0,
#: tight-tolerance shooting (DESIGN.md section 2a).
CASE5_PRINTED = {"LP1": 0.9385508, "LP2": 0.906931, "PD1": 1.8297367, "PD2": 2.2266866}


def _run(spec: dict):
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(runner, "SECTIONS", [s for s in runner.SECTIONS if s[0] in KEEP])
        res = run_study(spec, quick=True, progress=False)
    assert not res.failures, res.failures
    return res


def _study(spec: dict) -> dict:
    """The study's data as data.json holds it (strict JSON round trip)."""
    return plain(_run(spec).data)


@pytest.fixture(scope="module")
def physical_run():
    """The default study's SI rod as the reduced exact rod, operating at 3000 rpm."""
    return _run({"variant": "exact", "optimization": False})


@pytest.fixture(scope="module")
def physical(physical_run) -> dict:
    return plain(physical_run.data)


@pytest.fixture(scope="module")
def dimensionless() -> dict:
    """Table 6.1 case 5 as the reduced exact rod, no SI rod, no operating speed."""
    return _study({"design": {"S": 0.5, "xi": 0.01, "mu2": 0.02, "variant": "exact"},
                   "operating": {}, "optimization": False})


def _designs(data: dict) -> tuple[cs.Design, cs.Design, cs.RodUnits | None]:
    """The study's rod and the printed form, built afresh from the study's own numbers."""
    if data["design"]["si"] is not None:
        si = data["design"]["si"]
        keys = ("L", "r", "E", "I", "A", "rho", "m_slider", "mu_c", "mu_b", "mu_s", "c")
        rod, scales = cs.Design.from_physical(**{k: si[k] for k in keys}, variant="exact",
                                              modes=data["model"]["modes"])
    else:
        rod, scales = cs.Design(**data["design"]["dimensionless"], variant="exact",
                                modes=data["model"]["modes"]), None
    return rod, rod.replace(variant="printed", modes=1), scales


def _rpm_of(si: dict):
    """Omega -> rpm of the SI rod, from its first flexural frequency in closed form."""
    w1 = math.sqrt(si["E"] * si["I"] * math.pi**4 / (si["rho"] * si["A"] * si["L"] ** 4))
    return lambda omega: omega * w1 * 60.0 / (2.0 * math.pi)


@pytest.mark.parametrize("which", ["physical", "dimensionless"])
def test_the_sections_numbers_are_both_models_own(which, request):
    data = request.getfixturevalue(which)
    d = data["dissertation"]
    assert d["available"] and d["rod"]["variant"] == "exact" and d["printed"]["variant"] == "printed"
    rod, printed, scales = _designs(data)
    w = data["operating"]["omega"]
    assert d["operating"]["omega"] == w
    for side, design in (("rod", rod), ("printed", printed)):
        orb = cs.periodic_orbit(design, w)
        got = d["operating"][side]
        assert got["amplitude"] == pytest.approx(orb.amplitude, rel=1e-8)
        assert got["stable"] == orb.stable
        if scales is not None:
            st = cs.peak_stress(orb, scales)
            assert got["stress"]["bending_mpa"] == pytest.approx(st.bending / 1e6, rel=1e-6)
            # a combined stress only where the model has an axial force (the printed form's, eq. 4.9)
            assert got["stress"]["axial"] == (st.axial_tension is not None)
            if got["stress"]["axial"]:
                assert got["stress"]["combined_mpa"] == pytest.approx(st.combined / 1e6, rel=1e-6)
            else:
                assert got["stress"]["combined_mpa"] is None
            assert got["amplitude_mm"] == pytest.approx(1e3 * orb.amplitude * data["design"]["si"]["L"],
                                                        rel=1e-12)
        else:
            assert got["stress"] is None and got["amplitude_mm"] is None
    # the rod's side is the report's own orbit
    assert d["operating"]["rod"]["amplitude"] == data["operating"]["amplitude"]
    a0, a1 = d["operating"]["rod"]["amplitude"], d["operating"]["printed"]["amplitude"]
    assert d["operating"]["difference"]["amplitude_percent"] == pytest.approx(100 * (a1 - a0) / a0, rel=1e-12)

    lo, hi = data["response"]["omega_range"]
    rod_pts = cs.frequency_response(rod, omega=(lo, hi)).special_points
    pr_pts = cs.frequency_response(printed, omega=(lo, hi)).special_points
    assert [r["rod"]["label"] for r in d["special_points"]] == [sp.label for sp in rod_pts]
    assert [r["printed"]["label"] for r in d["special_points"]] == [sp.label for sp in pr_pts]
    assert not d["printed_only"]
    for row, a, b in zip(d["special_points"], rod_pts, pr_pts, strict=True):
        assert row["kind"] == a.kind == b.kind
        assert row["rod"]["omega"] == pytest.approx(a.omega, abs=1e-7)
        assert row["printed"]["omega"] == pytest.approx(b.omega, abs=1e-7)
        assert row["difference"]["omega"] == pytest.approx(row["printed"]["omega"] - row["rod"]["omega"],
                                                           abs=1e-14)
        assert row["difference"]["percent"] == pytest.approx(
            100 * (b.omega - a.omega) / a.omega, abs=1e-5)
        # the rod's points are the report's response's
        assert row["rod"]["omega"] in [p["omega"] for p in data["response"]["special_points"]]

    iv_r, iv_p = cs.instability_width(rod, near=2.0), cs.instability_width(printed, near=2.0)
    iv = d["instability"]
    for end in ("pd1", "pd2"):
        assert iv["rod"][end]["omega"] == pytest.approx(getattr(iv_r, end).omega, abs=1e-7)
        assert iv["printed"][end]["omega"] == pytest.approx(getattr(iv_p, end).omega, abs=1e-7)
    assert iv["rod"] == data["instability"]
    assert iv["difference"]["width"]["percent"] == pytest.approx(
        100 * (iv_p.width - iv_r.width) / iv_r.width, rel=1e-5)


def test_the_printed_side_is_table_6_1_case_5(dimensionless):
    """The printed equation's special points of case 5 are the tight-tolerance shooting values."""
    rows = dimensionless["dissertation"]["special_points"]
    got = {r["printed"]["label"]: r["printed"]["omega"] for r in rows}
    assert got.keys() == CASE5_PRINTED.keys()
    for label, w in CASE5_PRINTED.items():
        assert got[label] == pytest.approx(w, abs=2e-6), label


def test_speeds_in_rpm_are_the_rods_first_flexural_frequency(physical):
    d, si = physical["dissertation"], physical["design"]["si"]
    rpm = _rpm_of(si)
    assert d["operating"]["rpm"] == pytest.approx(DEFAULT_STUDY["operating"]["rpm"], rel=1e-12)
    assert rpm(d["operating"]["omega"]) == pytest.approx(d["operating"]["rpm"], rel=1e-12)
    for row in d["special_points"]:
        for side in ("rod", "printed"):
            assert row[side]["rpm"] == pytest.approx(rpm(row[side]["omega"]), rel=1e-12)
        want = rpm(row["printed"]["omega"]) - rpm(row["rod"]["omega"])
        assert row["difference"]["rpm"] == pytest.approx(want, rel=1e-9, abs=1e-9)
    for end in ("pd1", "pd2"):
        diff = d["instability"]["difference"][end]
        assert diff["rpm"] == pytest.approx(rpm(diff["omega"]), rel=1e-12)


def test_a_dimensionless_rod_has_no_si_numbers(dimensionless):
    d = dimensionless["dissertation"]
    assert d["operating"]["rpm"] is None and d["operating"]["difference"]["amplitude_mm"] is None
    for row in d["special_points"]:
        assert row["rod"]["rpm"] is row["printed"]["rpm"] is row["difference"]["rpm"] is None
    # no operating speed: the section is at the range's middle, as the verdict is
    assert d["operating"]["omega"] == pytest.approx(0.5 * (0.3 + 3.0))


def test_data_json_keys(physical):
    d = physical["dissertation"]
    assert {"available", "same", "rod", "printed", "left_out", "operating", "special_points", "printed_only",
            "instability", "response"} <= d.keys()
    assert d["printed"]["design"] == {k: physical["design"]["dimensionless"][k]
                                      for k in ("S", "xi", "mu2", "mu3", "mu4")}
    for side in ("rod", "printed"):
        assert {"amplitude", "amplitude_mm", "stable", "spectral_radius", "stress"} <= \
            d["operating"][side].keys()
        assert {"omega", "rpm", "amplitude", "amplitude_mm"} <= d["response"]["peak"][side].keys()
    assert {"amplitude_percent", "amplitude_mm", "bending_percent", "combined_percent"} == \
        d["operating"]["difference"].keys()
    assert {"omega", "percent", "rpm"} == d["special_points"][0]["difference"].keys()
    assert {"pd1", "pd2", "width"} == d["instability"]["difference"].keys()
    assert d["response"]["printed"]["complete"]
    n = physical["model"]["modes"]
    assert n >= 3 and d["left_out"] == [f"the rod's modes 2 to {n}"]


class _Spans(HTMLParser):
    """The data-key spans of the dissertation's section, with their texts."""

    def __init__(self) -> None:
        super().__init__(convert_charrefs=True)
        self.depth, self.spans, self.cur, self.text = 0, [], None, []

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "section":
            self.depth += a.get("id") == "dissertation" or self.depth > 0
        if self.depth and tag == "span" and "data-key" in a:
            self.cur = [a["data-key"], a["data-fmt"], ""]
            self.spans.append(self.cur)

    def handle_endtag(self, tag):
        if tag == "section" and self.depth:
            self.depth -= 1
        if tag == "span":
            self.cur = None

    def handle_data(self, data):
        if self.depth:
            self.text.append(data)
            if self.cur is not None:
                self.cur[2] += data


def _text(html_: str, tag: str = "") -> str:
    """Visible text of HTML (each tag replaced by ``tag``, entities decoded, whitespace joined)."""
    import html

    return " ".join(html.unescape(re.sub(r"<[^>]+>", tag, html_)).split())


def _lookup(data, key):
    for part in key.split("."):
        data = data[int(part)] if isinstance(data, list) else data[part]
    return data


@pytest.mark.parametrize("which", ["physical", "dimensionless"])
def test_the_page_shows_the_data(which, request):
    data = request.getfixturevalue(which)
    p = _Spans()
    # the section alone: the study ran only the sections it reads, not the ones the page has
    html_ = sections.section_dissertation(from_data(data), {})
    p.feed('<section id="dissertation">' + html_ + "</section>")
    # no table cell has a number of its own (identifiers such as PD1 are not numbers)
    bare = re.sub(r'<span class="n" data-key=[^>]*>[^<]*</span>', "", html_)
    loose = re.compile(r"(?<![\w^.])[-+]?\d+(\.\d+)?([eE][-+]?\d+)?(?![\w])")
    cells = [_text(c) for c in re.findall(r"<td[^>]*>(.*?)</td>", bare)]
    assert cells and not [c for c in cells if loose.search(c)]
    keys = {k for k, _, _ in p.spans}
    assert keys, "the section is on the page"
    for key, fmt, text in p.spans:
        v = _lookup(data, key)
        want = str(v) if fmt == "str" else ("\u2013" if fmt == "none" else
                                            (fmt[5:].split("|")[0 if v else 1] if fmt.startswith("bool:")
                                             else format(v, fmt)))
        assert text == want, key
    n = len(data["dissertation"]["special_points"])
    for i in range(n):
        assert f"dissertation.special_points.{i}.difference.percent" in keys
        assert (f"dissertation.special_points.{i}.difference.rpm" in keys) == (which == "physical")
    for end in ("pd1", "pd2"):
        assert f"dissertation.instability.difference.{end}.percent" in keys
    text = " ".join(" ".join(p.text).split())
    assert "the reduced exact rod" in text and "(4.21) as printed" in text
    assert ("rpm" in text) == (which == "physical")


def test_a_rod_that_is_the_printed_form_has_nothing_to_compare():
    data = _study({"design": {"S": 0.5, "xi": 0.01, "mu2": 0.02, "variant": "printed"},
                   "response": {"omega": [1.6, 2.6]}, "operating": {"omega": 1.7}, "optimization": False})
    d = data["dissertation"]
    assert d == {"available": False, "same": True, "note": d["note"]} and "nothing to compare" in d["note"]
    html = sections.section_dissertation(from_data(data), {})
    assert html.count("<p>") == 1 and "nothing to compare" in html


def test_a_failed_printed_response_is_one_line(monkeypatch):
    # the section imports it from the package when it runs
    package = importlib.import_module("cranksynth.core.continuation")
    real = package.frequency_response

    def failing(design, *a, **k):
        if getattr(design, "variant", None) == "printed":
            raise cs.ConvergenceError("no periodic orbit at Omega=1.234: Newton diverged")
        return real(design, *a, **k)

    monkeypatch.setattr(package, "frequency_response", failing)
    data = _study_failing({"design": {"S": 0.5, "xi": 0.01, "mu2": 0.02, "variant": "exact"},
                           "response": {"omega": [1.6, 2.6]}, "operating": {"omega": 1.7},
                           "optimization": False})
    d = data["dissertation"]
    assert "available" not in d and d["reason"].startswith("no periodic orbit at Omega=1.234")
    html = sections.section_dissertation(from_data(data), {})
    assert html.count('class="fail"') == 1 and "could not be computed" in html
    assert "Newton diverged" not in html          # the first clause only, as other sections do


def _study_failing(spec: dict) -> dict:
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(runner, "SECTIONS", [s for s in runner.SECTIONS if s[0] in KEEP])
        res = run_study(spec, quick=True, progress=False)
    assert [f.split(":")[0] for f in res.failures] == ["the dissertation's equation vs the rod failed"]
    return plain(res.data)


def test_the_printed_form_drops_what_it_does_not_model(physical):
    d = cs.Design(S=0.4, xi=0.02, mu2=0.03, mu3=0.001, mu4=0.002, eta=0.01, alpha2=3.0, offset=0.05,
                  slider_force=cs.SliderForce(crank_angle_deg=[0.0, 90.0, 180.0, 270.0, 360.0],
                                              force=[0.0, 0.01, 0.0, 0.0, 0.0]))
    p = printed_form(d)
    assert (p.variant, p.modes, p.offset, p.slider_force, p.eta) == ("printed", 1, 0.0, None, None)
    assert [getattr(p, k) for k in ("S", "xi", "mu2", "mu3", "mu4")] == [0.4, 0.02, 0.03, 0.001, 0.002]
    exact = cs.Design(S=0.4, xi=0.02, mu2=0.03, variant="exact")
    assert printed_form(exact) == exact.replace(variant="printed", modes=1)
    assert left_out(exact) == [f"the rod's modes 2 to {exact.modes}"]
    assert left_out(exact.replace(modes=1)) == []
    gone = left_out(d)
    assert any("offset (e/L = 0.05)" in g for g in gone) and any("slider" in g for g in gone)
    # the page says so, above the numbers
    data = {**physical, "dissertation": {**physical["dissertation"], "left_out": gone}}
    html = sections.section_dissertation(from_data(data), {})
    assert html.index("The printed equation leaves out") < html.index("<h3>")
    assert "piston-pin offset" in html


def test_a_distributed_rod_with_an_offset_against_the_printed_form():
    """The section on the distributed rod (pin offset e/L = 0.02): the numbers are both models' own,
    and the page names what the printed form leaves out."""
    from test_distributed_report import study_run

    design = {"S": 0.5, "xi": 0.01, "mu2": 0.02, "eta": 0.005, "alpha2": 3.1, "offset": 0.02}
    run = study_run({"design": design})
    runner.section_response(run)
    runner.section_operating(run)
    runner.section_dissertation(run)
    d = plain(run.data["dissertation"])
    rod = cs.Design(**design)
    w = d["operating"]["omega"]
    assert d["rod"]["variant"] == "distributed"
    assert d["operating"]["rod"]["amplitude"] == pytest.approx(cs.periodic_orbit(rod, w).amplitude, rel=1e-8)
    printed = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="printed")
    assert d["operating"]["printed"]["amplitude"] == pytest.approx(cs.periodic_orbit(printed, w).amplitude,
                                                                   rel=1e-8)
    assert d["instability"] is None and "not in this report" in d["instability_note"]
    assert any("offset (e/L = 0.02)" in g for g in d["left_out"])
    assert any("distributed rod (eta = 0.005" in g for g in d["left_out"])
    text = _text(sections.section_dissertation(from_data({"dissertation": d, "verdict": {}}), {}))
    assert "The printed equation leaves out what this rod has: the piston-pin offset (e/L = 0.02); " \
           "the axial field" in text
    assert "Not compared: the rod's instability interval is not in this report" in text


def test_the_figure_draws_both_responses(physical_run, physical):
    from cranksynth.report._figures import PRINTED_COLOR, STUDY_FIGURES, fig_dissertation, plt

    assert STUDY_FIGURES["dissertation"] is fig_dissertation
    fig = fig_dissertation(physical, physical_run.objects)
    try:
        ax = fig.axes[0]
        colours = {line.get_color() for line in ax.get_lines() if line.get_gid() in ("stable", "unstable")}
        assert colours == {"tab:blue", PRINTED_COLOR}
        printed = physical_run.objects["dissertation_branch"]
        curve = [line for line in ax.get_lines()
                 if line.get_color() == PRINTED_COLOR and line.get_gid() in ("stable", "unstable")]
        # every point of the printed branch (pieces of one stability share their end points)
        drawn = np.unique(np.concatenate([line.get_xdata() for line in curve]))
        assert np.array_equal(drawn, np.unique(np.asarray(printed.omega)))
        dotted = [line.get_xdata()[0] for line in ax.get_lines() if line.get_linestyle() == ":"]
        assert physical["dissertation"]["operating"]["omega"] in dotted
        labels = [t.get_text() for t in ax.get_legend().get_texts()]
        assert "(4.21) as printed" in labels[0] and labels[1].startswith("the rod: the reduced exact rod")
    finally:
        plt.close(fig)


def test_an_interval_beyond_its_search_range_reads_as_a_bound(dimensionless):
    """Both intervals searched over (1.9, 2.1), inside the case-5 interval (1.83, 2.23): neither
    end is found, the widths are lower bounds and no difference is claimed."""
    from cranksynth.rod.units import units_of
    from cranksynth.study.dissertation import _interval

    rod = cs.Design(S=0.5, xi=0.01, mu2=0.02, variant="exact")
    ivs = [cs.instability_width(d, near=2.0, omega=(1.9, 2.1)) for d in (rod, printed_form(rod))]
    assert [iv.status.value for iv in ivs] == ["bound", "bound"]
    iv = _interval(*ivs, units_of(None))
    assert iv["difference"]["width"] == {"omega": None, "percent": None, "rpm": None}
    data = {**dimensionless, "dissertation": {**dimensionless["dissertation"], "instability": iv}}
    text = _text(sections.section_dissertation(from_data(data), {}), " ")      # table cells apart
    part = text[text.index("Principal parametric instability interval"):]
    assert "lower end (PD1) Omega < 1.900000 Omega < 1.900000 \u2013" in part
    assert "upper end (PD2) Omega > 2.100000 Omega > 2.100000 \u2013" in part
    assert "width PD2 \u2212 PD1 Omega \u2265 0.200000 Omega \u2265 0.200000 \u2013" in part
