"""The reproduction report: ``report.md`` and ``report.html`` with our numbers beside the
paper's and a computed verdict for each claim (`render_markdown`,
`render_html` of a `Report`)."""

from __future__ import annotations

import os
import platform
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from bvphys.experiments.common import Result, RunContext, Table


def _cell(v: Any) -> str:
    """One Markdown table cell: floats to 3 decimals, a ``|`` escaped."""
    return (f"{v:.3f}" if isinstance(v, float) else str(v)).replace("|", "\\|")


def _md_table(t: Table) -> str:

    lines = [
        f"**{t.title}**",
        "",
        "| " + " | ".join(t.columns) + " |",
        "|" + "---|" * len(t.columns),
    ]
    lines += ["| " + " | ".join(_cell(v) for v in row) + " |" for row in t.rows]
    if t.note:
        lines += ["", f"_{t.note}_"]
    return "\n".join(lines)


def _header(ctx: RunContext, total: float) -> list[str]:
    now = datetime.now(UTC).strftime("%Y-%m-%d %H:%M UTC")
    lines = [
        f"Run {now} on {platform.node() or 'unknown'} ({platform.machine()}, "
        f"{os.cpu_count()} cores), seed {ctx.seed}, {total:.0f} s in all."
    ]
    if ctx.quick:
        lines.insert(
            0,
            "> **REDUCED RUN (`--quick`)**: short training, fewer runs and "
            "vehicles. Its numbers show that everything works, not the paper's "
            "figures; run `bvphys reproduce` for those.",
        )
    return lines


@dataclass(frozen=True)
class Report:
    """Everything a report shows: per-scenario results, claims, stage timings."""

    sections: list[tuple[str, Result]]
    claims: list[dict[str, Any]]
    timings: list[tuple[str, float]]
    total: float
    ctx: RunContext
    out: Path


def render_markdown(rep: Report) -> str:
    lines = ["# bvphys: reproduction of Gillespie et al. (2019)", ""]
    lines += _header(rep.ctx, rep.total) + [""]
    lines += ["## Claims", "", "| verdict | claim | evidence |", "|---|---|---|"]
    lines += [
        "| " + " | ".join(_cell(c[k]) for k in ("verdict", "claim", "evidence")) + " |"
        for c in rep.claims
    ]
    lines += ["", "## Stages", "", "| stage | seconds |", "|---|---|"]
    lines += [f"| {n} | {t:.1f} |" for n, t in rep.timings]
    for name, r in rep.sections:
        lines += ["", f"## {name}", ""]
        for t in r.tables:
            lines += [_md_table(t), ""]
        for f in r.figures:
            rel = os.path.relpath(f, rep.out)
            if f.endswith(".png"):
                lines += [f"![{name}]({rel})", ""]
            elif f.endswith(".gif"):  # an animation: linked, not inlined
                lines += [f"[animation: {os.path.basename(f)}]({rel})", ""]
    return "\n".join(lines) + "\n"


#: The report page's style (the body is the Markdown report, rendered).
_STYLE = (
    "body{font-family:sans-serif;max-width:1100px;margin:auto}"
    "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
    "padding:2px 6px;text-align:right}blockquote{background:#fff4d6;padding:4px 12px}"
)


def render_html(rep: Report) -> str:
    """``report.html``: the Markdown report (`render_markdown`) rendered by markdown-it-py
    (CommonMark with tables), so both files say the same and no markup is shown raw."""
    from markdown_it import MarkdownIt

    body = MarkdownIt("commonmark").enable("table").render(render_markdown(rep))
    return (
        "<!doctype html><html><head><meta charset='utf-8'><title>bvphys reproduction"
        f"</title><style>{_STYLE}</style></head><body>\n{body}</body></html>\n"
    )
