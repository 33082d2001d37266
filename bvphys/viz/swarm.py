"""Figures of the swarm studies (matplotlib, Agg, imported lazily): data in, Figure out."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

from bvphys.viz.plots import _figure

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def crowd_figure(rows: list[dict[str, Any]], duration: float) -> Figure:
    """Left: success (%) at ``duration`` against the vehicles per world N (log axis),
    one curve per class and sigma, 2-SE bars over worlds (a learnt class: mean over its
    seeds). Right: the median time to arrive (s) of those that arrived.
    ``rows``: ``{"class", "sigma", "N", "successD", "seD", "arrive_median"}``."""
    fig = _figure(9.6, 4.0)
    ax, bx = fig.subplots(1, 2)
    d = f"{duration:g}"
    keys = list(dict.fromkeys((r["class"], r["sigma"]) for r in rows))
    for i, (c, sigma) in enumerate(keys):
        rs = sorted(
            (r for r in rows if (r["class"], r["sigma"]) == (c, sigma)), key=lambda r: r["N"]
        )
        n = [r["N"] for r in rs]
        label = f"{c}, sigma {sigma:g}" if len({k[1] for k in keys}) > 1 else c
        ax.errorbar(
            n,
            [100 * r[f"success{d}"] for r in rs],
            yerr=[200 * r[f"se{d}"] for r in rs],
            color=f"C{i}",
            marker="o",
            capsize=3,
            label=label,
        )
        t = [np.nan if r["arrive_median"] is None else r["arrive_median"] for r in rs]
        bx.plot(n, t, color=f"C{i}", marker="o", label=label)
    for a in (ax, bx):
        a.set_xscale("log")
        a.set_xlabel("vehicles per world N")
        a.grid(alpha=0.3)
    ax.set_ylabel(f"success at {d} s (%): true S >= 3.3")
    ax.set_ylim(-2, 102)
    ax.legend(fontsize=8)
    bx.set_ylabel("median time to arrive (s)")
    ax.set_title("a crowd on one source (physics, colliding)", fontsize=9)
    return fig


def mutual_figure(rows: list[dict[str, Any]], times: list[float]) -> Figure:
    """The Clark-Evans ratio R (mean nearest-neighbour distance over its value for as
    many points placed at random) against time, one curve per class with 2-SE bars over
    worlds; R < 1 clustered, R > 1 spread out. ``rows``: ``{"class", "R", "R_se"}``."""
    fig = _figure(6.4, 4.2)
    ax = fig.subplots()
    for i, r in enumerate(rows):
        ax.errorbar(
            times,
            r["R"],
            yerr=2 * np.asarray(r["R_se"]),
            color=f"C{i}",
            marker="o",
            capsize=3,
            label=r["class"],
        )
    ax.axhline(1.0, color="k", lw=0.8, ls=":")
    ax.set_xlabel("time (s)")
    ax.set_ylabel("Clark-Evans R (nearest-neighbour distance / random)")
    ax.set_title("vehicles that see each other's light, no fixed light", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    return fig
