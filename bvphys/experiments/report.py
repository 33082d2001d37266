"""The reproduction report: ``report.md`` and ``report.html`` with our numbers beside the
paper's and a computed verdict for each claim (`render_markdown`,
`render_html` of a `Report`)."""

from __future__ import annotations

import html
import os
import platform
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from bvphys.experiments.common import Result, RunContext, Table


def _md_table(t: Table) -> str:
    def cell(v: Any) -> str:
        return f"{v:.3f}" if isinstance(v, float) else str(v)

    lines = [
        f"**{t.title}**",
        "",
        "| " + " | ".join(t.columns) + " |",
        "|" + "---|" * len(t.columns),
    ]
    lines += ["| " + " | ".join(cell(v) for v in row) + " |" for row in t.rows]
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
    lines += [f"| {c['verdict']} | {c['claim']} | {c['evidence']} |" for c in rep.claims]
    lines += ["", "## Stages", "", "| stage | seconds |", "|---|---|"]
    lines += [f"| {n} | {t:.1f} |" for n, t in rep.timings]
    for name, r in rep.sections:
        lines += ["", f"## {name}", ""]
        for t in r.tables:
            lines += [_md_table(t), ""]
        for f in r.figures:
            if f.endswith(".png"):
                rel = os.path.relpath(f, rep.out)
                lines += [f"![{name}]({rel})", ""]
    return "\n".join(lines) + "\n"


def render_html(rep: Report) -> str:
    e = html.escape
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'><title>bvphys reproduction"
        "</title><style>body{font-family:sans-serif;max-width:1100px;margin:auto}"
        "table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #bbb;"
        "padding:2px 6px;text-align:right}.supported{color:#070}"
        ".not{color:#a00}</style></head><body>",
        "<h1>bvphys: reproduction of Gillespie et al. (2019)</h1>",
    ]
    parts += [f"<p>{e(line.lstrip('> '))}</p>" for line in _header(rep.ctx, rep.total)]
    parts.append("<h2>Claims</h2><table><tr><th>verdict</th><th>claim</th><th>evidence</th></tr>")
    for c in rep.claims:
        cls = "supported" if c["verdict"] == "supported" else "not"
        parts.append(
            f"<tr><td class='{cls}'>{e(c['verdict'])}</td><td>{e(c['claim'])}</td>"
            f"<td>{e(c['evidence'])}</td></tr>"
        )
    parts.append("</table><h2>Stages</h2><table>")
    parts += [f"<tr><td>{e(n)}</td><td>{t:.1f} s</td></tr>" for n, t in rep.timings]
    parts.append("</table>")
    for name, r in rep.sections:
        parts.append(f"<h2>{e(name)}</h2>")
        for t in r.tables:
            parts.append(
                f"<p><b>{e(t.title)}</b></p><table><tr>"
                + "".join(f"<th>{e(c)}</th>" for c in t.columns)
                + "</tr>"
            )
            for row in t.rows:
                parts.append(
                    "<tr>"
                    + "".join(
                        f"<td>{v:.3f}</td>" if isinstance(v, float) else f"<td>{e(str(v))}</td>"
                        for v in row
                    )
                    + "</tr>"
                )
            parts.append("</table>")
            if t.note:
                parts.append(f"<p><i>{e(t.note)}</i></p>")
        for f in r.figures:
            if f.endswith(".png"):
                parts.append(f"<img src='{e(os.path.relpath(f, rep.out))}' width='600'>")
    parts.append("</body></html>")
    return "\n".join(parts) + "\n"
