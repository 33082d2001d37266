"""Matplotlib figures (Agg, imported lazily): each function takes data and returns a Figure.

Library code never calls ``plt.show()``; `save_figure` writes PNG and PDF atomically.
"""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from bvphys.io.files import atomic_open

if TYPE_CHECKING:
    from matplotlib.figure import Figure

FloatArray = NDArray[np.float64]


def _figure(w: float = 6.4, h: float = 4.0) -> Figure:
    import matplotlib

    matplotlib.use("Agg", force=False)
    from matplotlib.figure import Figure

    return Figure(figsize=(w, h), dpi=100, layout="constrained")


def save_figure(
    fig: Figure,
    stem: str | os.PathLike[str],
    formats: Sequence[str] = ("png", "pdf"),
) -> list[str]:
    """Write ``stem.png`` and ``stem.pdf`` atomically; returns the paths."""
    paths = []
    for fmt in formats:
        path = Path(f"{stem}.{fmt}")
        with atomic_open(path, "wb") as fh:
            fig.savefig(fh, format=fmt)
        paths.append(str(path))
    return paths


def history_figure(history: list[dict[str, Any]], title: str = "") -> Figure:
    """Return per iteration (raw and smoothed); below it SPSA's perturbation size and
    gradient norm, or CMA-ES's step size and the best candidate's return."""
    from bvphys.analysis.smoothing import smooth

    fig = _figure(7.0, 5.0)
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    k = np.array([h["iteration"] for h in history])
    r = np.array([h["return"] for h in history])
    ax1.plot(k, r, color="0.7", lw=0.8, label="R per iteration")
    ax1.plot(k, smooth(r, 20), color="C0", lw=1.5, label="moving average (20)")
    ax1.set_ylabel("return R")
    ax1.legend(loc="lower right")
    ax1.set_title(title or "training history")
    if history and "cma_sigma" in history[0]:  # CMA-ES
        ax1.plot(k, [h["return_best"] for h in history], color="C3", lw=0.8, label="best")
        ax1.legend(loc="lower right")
        ax2.semilogy(k, [h["cma_sigma"] for h in history], color="C2", label="CMA-ES step")
    else:
        ax2.semilogy(k, [h["grad_norm"] + 1e-300 for h in history], color="C1", label="|grad R|")
        ax2.semilogy(k, [h["c_k"] for h in history], color="C2", label="c_k")
    ax2.set_xlabel("iteration")
    ax2.legend(loc="upper right")
    return fig


def fig2_figure(
    sigmas: FloatArray,
    mean: FloatArray,
    lo: FloatArray,
    hi: FloatArray,
    paper: dict[str, float] | None = None,
) -> Figure:
    """Fig. 2: stimulus at the RBF zero crossing against sigma (mean, min-max band)."""
    fig = _figure()
    ax = fig.subplots()
    ax.fill_between(sigmas, lo, hi, color="0.8", label="min-max over runs")
    ax.plot(sigmas, mean, color="red", lw=1.5, label="mean")
    ax.axhline(3.99, color="k", ls=":", lw=1, label="ideal S = 3.99")
    if paper:
        ax.plot(list(paper), list(paper.values()), "kx", label="paper (quoted values)")
    ax.set_xlabel("sensor noise sigma")
    ax.set_ylabel("S at the equilibrium (F = 0)")
    ax.set_title("Stimulus at the RBF zero crossing (Fig. 2)")
    ax.legend(loc="lower left")
    return fig


def fig3_figure(s: FloatArray, curves: dict[str, FloatArray]) -> Figure:
    """Fig. 3: learnt RBF connection functions, one colour per group ``(runs, len(s))``."""
    fig = _figure()
    ax = fig.subplots()
    colours = ["turquoise", "plum", "C0", "C1"]
    for (label, ys), col in zip(curves.items(), colours):
        for i, y in enumerate(np.atleast_2d(ys)):
            ax.plot(s, y, color=col, lw=1, label=label if i == 0 else None)
    ax.plot(s, 4 - s, "k--", lw=1, label="naive 4 - s")
    ax.axhline(0, color="k", lw=0.5)
    ax.set_xlabel("stimulus s")
    ax.set_ylabel("wheel speed F(s)")
    ax.set_title("Learnt connection functions (Fig. 3)")
    ax.legend()
    return fig


def fig4_figure(
    t: FloatArray, means: dict[str, FloatArray], reference: FloatArray, sigma: float
) -> Figure:
    """Fig. 4: mean x, y, theta over time per controller ``(T+1, 3)``, and the noise-free
    trajectory from the moment equations (dashed)."""
    fig = _figure(6.4, 6.4)
    axes = fig.subplots(3, 1, sharex=True)
    for i, (ax, name) in enumerate(zip(axes, ("x", "y", "theta"))):
        for label, m in means.items():
            ax.plot(t, m[:, i], lw=1.3, label=label)
        ax.plot(t, reference[:, i], "r--", lw=1, label="noise-free (moments)")
        ax.set_ylabel(name)
    axes[0].legend(loc="lower right")
    axes[0].set_title(f"Mean of the trajectories, sigma = {sigma:g} (Fig. 4)")
    axes[-1].set_xlabel("time")
    return fig


def fig5_figure(
    stimulus: Any,
    paths: FloatArray,
    success: NDArray[np.bool_],
    start: Any,
    title: str,
    extent: float = 3.2,
) -> Figure:
    """Fig. 5: successful trajectories ``paths (T+1, B, 3)`` over a stimulus heat map."""
    fig = _figure(5.5, 5.0)
    ax = fig.subplots()
    g = np.linspace(-extent, extent, 200)
    X, Y = np.meshgrid(g, g)
    im = ax.imshow(
        stimulus.value(X, Y),
        extent=(-extent, extent, -extent, extent),
        origin="lower",
        cmap="viridis",
    )
    fig.colorbar(im, ax=ax, label="S(x)")
    for b in np.flatnonzero(success):
        ax.plot(paths[:, b, 0], paths[:, b, 1], color="white", lw=0.6, alpha=0.8)
    ax.plot([start[0]], [start[1]], marker="^", color="blue", ms=9, ls="none")
    cx, cy = stimulus.primary_centre
    ax.plot([cx], [cy], marker="*", color="red", ms=12, ls="none")
    ax.set_xlim(-extent, extent)
    ax.set_ylim(-extent, extent)
    ax.set_title(title)
    ax.set_aspect("equal")
    return fig


def frontier_figure(
    points: list[dict[str, Any]],
    lines: list[dict[str, Any]],
    refs: list[dict[str, Any]],
    paper: float | None,
    title: str,
) -> Figure:
    """Success at 8 s (x) against success at 20 s (y), in %: CMA-ES points by objective
    weights (their upper-right hull is the frontier found), the lines a (4 - s) as a
    curve, reference controllers as labelled markers, the paper's value as a line."""
    fig = _figure(6.5, 5.5)
    ax = fig.subplots()
    weights = sorted({q["weights"] for q in points})
    for i, w in enumerate(weights):
        qs = [q for q in points if q["weights"] == w]
        ax.scatter(
            [100 * q["success@8"] for q in qs],
            [100 * q["success@20"] for q in qs],
            color=f"C{i}",
            marker="o",
            s=30,
            label=f"CMA-ES, weights {w}",
        )
    xy = sorted((100 * q["success@8"], 100 * q["success@20"]) for q in points)
    hull, best_y = [], -1.0
    for x, y in reversed(xy):  # points not beaten on both axes
        if y > best_y:
            hull.append((x, y))
            best_y = y
    if hull:
        hx, hy = zip(*sorted(hull))
        ax.step(hx, hy, where="pre", color="k", lw=1.2, label="frontier found")
    if lines:
        ax.plot(
            [100 * ln["success@8"] for ln in lines],
            [100 * ln["success@20"] for ln in lines],
            color="0.5",
            ls="--",
            marker=".",
            label="lines a (4 - s)",
        )
    for r, m in zip(refs, "sDP^v"):
        ax.scatter(
            [100 * r["success@8"]],
            [100 * r["success@20"]],
            marker=m,
            s=70,
            color="k",
            facecolors="none",
            label=r["name"],
        )
    if paper is not None:
        ax.axvline(paper, color="C3", ls=":", label=f"paper's RBF ({paper:g}%, Table II)")
    ax.set_xlabel("success at 8 s (%)")
    ax.set_ylabel("success at 20 s (%)")
    ax.set_xlim(0, 100)
    ax.set_ylim(0, 100)
    ax.set_title(title)
    ax.legend(loc="lower left", fontsize=7)
    return fig


def _success_curve(ax: Any, i: int, x: Any, success: Any, se: Any, label: str) -> None:
    """One curve of success (fractions, plotted in %) with 2-SE bars, colour ``C{i}``."""
    ax.errorbar(
        x,
        100 * np.asarray(success),
        yerr=200 * np.asarray(se),
        color=f"C{i}",
        marker="o",
        capsize=3,
        label=label,
    )


def _success_axes(ax: Any, xlabel: str, title: str) -> None:
    """Labels, grid and legend of a Table II success-at-8-s plot."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel("Table II success at 8 s (%)")
    ax.set_title(title, fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)


def tau_figure(curves: dict[float, dict[str, Any]], title: str) -> Figure:
    """Success at 8 s (%) against the filter's tau (s), one curve per sigma: for each
    tau the best line ``a (4 - s~)`` of the grid, with 2-SE bars; tau = 0 is no filter.
    ``curves[sigma] = {"taus": [...], "success": [...], "se": [...]}`` (fractions)."""
    fig = _figure(6.4, 4.2)
    ax = fig.subplots()
    for i, (sigma, c) in enumerate(sorted(curves.items())):
        _success_curve(ax, i, c["taus"], c["success"], c["se"], f"sigma = {sigma:g}")
    _success_axes(ax, "filter time constant tau (s); 0 = raw readings", title)
    return fig


def beyond_frontier_figure(
    rows: list[dict[str, Any]], paper: dict[float, float], title: str
) -> Figure:
    """Success at 8 s (%) against sigma: the CMA-ES frontier without and with the learnt
    filter (best over runs), the reference controllers, and the paper's RBF column.
    ``rows``: ``{"sigma", "name", "success", "se"}`` (fractions)."""
    fig = _figure(6.4, 4.4)
    ax = fig.subplots()
    names = list(dict.fromkeys(r["name"] for r in rows))
    for i, name in enumerate(names):
        rs = sorted((r for r in rows if r["name"] == name), key=lambda r: r["sigma"])
        x = [r["sigma"] for r in rs]
        _success_curve(ax, i, x, [r["success"] for r in rs], [r["se"] for r in rs], name)
    if paper:
        xs = sorted(paper)
        ax.plot(xs, [paper[x] for x in xs], "k*", ms=9, label="paper's RBF (Table II, 50 trials)")
    _success_axes(ax, "sigma", title)
    return fig


def ladder_figure(rows: list[dict[str, Any]], duration: float, title: str) -> Figure:
    """Table II success (%) at ``duration`` against sigma, one curve per ladder class
    (learnt classes: the mean over training seeds, 2-SE bars, the worst seed dotted).
    ``rows``: ``{"class", "sigma", "successD", "seD", "worstD"}`` (fractions)."""
    fig = _figure(6.6, 4.6)
    ax = fig.subplots()
    d = f"{duration:g}"
    names = list(dict.fromkeys(r["class"] for r in rows))
    for i, name in enumerate(names):
        rs = sorted((r for r in rows if r["class"] == name), key=lambda r: r["sigma"])
        x = [r["sigma"] for r in rs]
        _success_curve(ax, i, x, [r[f"success{d}"] for r in rs], [r[f"se{d}"] for r in rs], name)
        worst = [r[f"worst{d}"] for r in rs]
        if any(w != r[f"success{d}"] for w, r in zip(worst, rs)):
            ax.plot(x, 100 * np.asarray(worst), color=f"C{i}", ls=":", lw=1)
    ax.set_ylim(-2, 102)
    import textwrap

    _success_axes(ax, "noise intensity sigma", textwrap.fill(title, 90))
    ax.set_ylabel(f"Table II success at {d} s (%)")
    return fig
