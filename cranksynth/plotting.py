"""Matplotlib figures in the dissertation's style (Agg backend, no display)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def plot_trajectory(tr, ax=None):
    """v(t) of a :class:`~cranksynth.simulate.Trajectory`; returns the figure."""
    if ax is None:
        fig, ax = plt.subplots(figsize=(7, 3.2))
    else:
        fig = ax.figure
    ax.plot(tr.t, tr.v, lw=0.8)
    ax.set_xlabel("dimensionless time t")
    ax.set_ylabel("v = v_mid / L")
    d = tr.design
    ax.set_title(f"S={d.S:g}, xi={d.xi:g}, mu2={d.mu2:g}, Omega={tr.omega:g}", fontsize=9)
    fig.tight_layout()
    return fig
