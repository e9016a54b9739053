"""Figures: they build, stability is drawn solid/dashed where it should be, points are labelled."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pytest

import cranksynth as cs
from cranksynth import files
from cranksynth.plotting import (
    STABLE_STYLE,
    UNSTABLE_STYLE,
    plot_branch,
    plot_orbit,
    plot_trajectory,
    special_label,
    stability_segments,
)


@pytest.fixture(autouse=True)
def _no_show_and_close(monkeypatch):
    def show(*a, **k):
        raise AssertionError("plotting must never call plt.show")

    monkeypatch.setattr(plt, "show", show)
    yield
    plt.close("all")


@pytest.fixture(scope="module")
def fold_branch():
    """Case 5 over the primary resonance: stable, unstable between LP1 and LP2, stable."""
    return cs.frequency_response(cs.case(5), omega=(0.8, 1.1))


@pytest.fixture(scope="module")
def pd_branches():
    """Case 5 around PD1, and the period-2 branch leaving it."""
    br = cs.frequency_response(cs.case(5), omega=(1.7, 2.0))
    b2 = cs.period_doubled_branch(br.points("PD")[0], omega=(1.7, 2.0))
    return br, b2


def branch_lines(ax):
    return [ln for ln in ax.lines if ln.get_gid() in ("stable", "unstable")]


@pytest.mark.parametrize("stable", [
    [True], [False], [True, True, True], [True, False], [False, True, True, False],
    [True, True, False, False, False, True, True, False],
])
def test_stability_segments_cover_the_branch(stable):
    s = np.array(stable)
    segs = stability_segments(s)
    assert segs[0][0] == 0 and segs[-1][1] == len(s)
    for i, (a, b, st) in enumerate(segs):
        last = i == len(segs) - 1
        inner = s[a:b] if last else s[a:b - 1]   # the joint point belongs to the next run
        assert inner.size and np.all(inner == st)
        if not last:
            assert segs[i + 1][0] == b - 1 and segs[i + 1][2] != st
    assert len(segs) == 1 + int(np.count_nonzero(s[1:] != s[:-1]))


def test_branch_lines_follow_stability(fold_branch):
    br = fold_branch
    assert br.stable.any() and not br.stable.all()
    fig = plot_branch(br)
    lines = branch_lines(fig.axes[0])
    assert len(lines) == len(stability_segments(br.stable)) >= 3
    pos = 0
    for i, ln in enumerate(lines):
        x, y = ln.get_xdata(), ln.get_ydata()
        n = len(x)
        np.testing.assert_array_equal(x, br.omega[pos:pos + n])
        np.testing.assert_array_equal(y, br.amplitude[pos:pos + n])
        last = i == len(lines) - 1
        st = br.stable[pos:pos + n if last else pos + n - 1]
        assert np.all(st) or not np.any(st)
        want = STABLE_STYLE if st[0] else UNSTABLE_STYLE
        assert ln.get_linestyle() == want
        assert ln.get_gid() == ("stable" if st[0] else "unstable")
        pos += n - 1
    assert pos == len(br) - 1
    # the dashed part lies between the two folds
    dashed = np.concatenate([ln.get_xdata() for ln in lines if ln.get_linestyle() == UNSTABLE_STYLE])
    lps = sorted(sp.omega for sp in br.points("LP"))
    assert dashed.min() >= lps[0] - 1e-3 and dashed.max() <= lps[1] + 1e-3


def test_special_points_marked_and_labelled(fold_branch):
    br = fold_branch
    fig = plot_branch(br)
    ax = fig.axes[0]
    texts = ax.texts
    assert [t.get_text() for t in texts] == [sp.label for sp in br.special_points]
    for t, sp in zip(texts, br.special_points, strict=True):
        assert t.xy == (sp.omega, sp.amplitude)
    markers = [ln for ln in ax.lines if (ln.get_gid() or "").startswith("special:")]
    assert [ln.get_gid() for ln in markers] == [f"special:{sp.kind}" for sp in br.special_points]
    # special=False draws neither markers nor labels
    ax2 = plot_branch(br, special=False).axes[0]
    assert not ax2.texts and len(branch_lines(ax2)) == len(ax2.lines)


def test_several_branches_on_one_axis(pd_branches, tmp_path):
    br, b2 = pd_branches
    fig = plot_branch([br, b2], label=["period 1", "period 2"])
    ax = fig.axes[0]
    assert len(fig.axes) == 1
    texts = [t.get_text() for t in ax.texts]
    assert texts == ([sp.label for sp in br.special_points]
                     + [special_label(sp, 2) for sp in b2.special_points])
    assert "PD1" in texts
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    assert legend == ["period 1", "period 2"]
    colours = {ln.get_color() for ln in branch_lines(ax)}
    assert len(colours) == 2
    # adding a branch to an existing axis reuses it and continues the colour cycle
    fig2 = plot_branch(br, ax=ax, special=False, label="again")
    assert fig2 is fig and len({ln.get_color() for ln in branch_lines(ax)}) == 3
    files.save_figure(fig, tmp_path / "b.png")
    assert (tmp_path / "b.png").read_bytes()[:4] == b"\x89PNG"


def test_special_label():
    sp = cs.SpecialPoint(kind="PD", omega=2.0, label="PD1")
    assert special_label(sp) == "PD1" and special_label(sp, 2) == "PD1 (2T)"


def test_label_and_colour_counts_checked(fold_branch):
    with pytest.raises(ValueError, match="label"):
        plot_branch([fold_branch, fold_branch], label=["one"])
    with pytest.raises(ValueError, match="color"):
        plot_branch([fold_branch, fold_branch], color=["r", "g", "b"])


def test_plot_orbit_two_panels():
    orb = cs.periodic_orbit(cs.case(5), omega=2.1)   # inside the PD nose: unstable
    assert not orb.stable
    fig = plot_orbit(orb)
    ax_t, ax_m = fig.axes
    trace = ax_t.lines[0]
    np.testing.assert_array_equal(trace.get_xdata(), orb.t)
    np.testing.assert_array_equal(trace.get_ydata(), orb.v)
    assert ax_t.get_xlim() == (0.0, orb.period)
    mults = [ln for ln in ax_m.lines if ln.get_marker() == "x"]
    assert len(mults) == 1
    np.testing.assert_array_equal(mults[0].get_xdata(), orb.multipliers.real)
    np.testing.assert_array_equal(mults[0].get_ydata(), orb.multipliers.imag)
    # the unit circle is drawn and the whole multiplier set is in view
    circle = ax_m.lines[0]
    np.testing.assert_allclose(np.hypot(circle.get_xdata(), circle.get_ydata()), 1.0)
    lim = ax_m.get_xlim()[1]
    assert lim >= np.abs(orb.multipliers).max()
    assert "unstable" in ax_m.get_title()


def test_plot_trajectory():
    tr = cs.simulate(cs.case(5), 0.5, t_end=20.0)
    fig = plot_trajectory(tr)
    np.testing.assert_array_equal(fig.axes[0].lines[0].get_ydata(), tr.v)
