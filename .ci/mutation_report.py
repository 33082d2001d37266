"""Write docs/mutation.md from a finished mutmut run (``.ci/mutation`` calls this).

Runs in the mutation environment (mutmut 3.10, as pinned in pyproject's ``mutation``
extra) from the repository root, after ``mutmut run``. Two passes are read: the
reference pass (``mutants/``, compiled kernels, every mutant of the modules in
pyproject's ``[tool.mutmut]``) and, where it ran, the kernel pass
(``.mutation-kernels/``, the kernels' Python source under ``NUMBA_DISABLE_JIT``, a
seeded sample of each module's mutants: ``.ci/mutation_kernels.toml``). Each pass's
verdicts are collected in its own directory (mutmut reads its configuration from the
working directory) by this script with ``--collect``.

An equivalent mutant is argued in ``docs/mutation_equivalent.toml``: its ``change`` (the
mutant's diff in one line) must still match, or the argument is void (the code moved
on). An argument that rests on other code names the test that proves it, ``proof =
"tests/...py::test_name"``, with that test's ``digest`` (``--digest SPEC`` prints it):
when the test's source changes the digest no longer matches and the argument is void
until it is argued again.

    python .ci/mutation_report.py [--seconds N] [--mode fresh|resume]
    python .ci/mutation_report.py --digest tests/model/test_x.py::test_y
"""

from __future__ import annotations

import argparse
import ast
import datetime
import hashlib
import json
import subprocess
import sys
import tomllib
from collections import Counter
from pathlib import Path
from typing import Any

EQUIVALENT = Path("docs/mutation_equivalent.toml")
KERNEL_PASS = Path(".mutation-kernels")
CONSTANTS = Path(".mutation-constants/constants.json")
TARGET = 0.90
KILLED = {"killed", "timeout", "caught by type check", "segfault"}
PASSES = {
    "fresh": "a fresh run of every mutant",
    "resume": "a --resume pass: the mutants whose tests changed since the last run",
    "stopped": "a fresh run stopped before every mutant ran: see the incomplete rows",
    "fast": "the fast tier: a seeded sample of each module's mutants, no constants pass",
}


def change_of(diff: str) -> str:
    """The mutant's change in one line: ``old -> new`` of the first changed lines."""
    minus = [
        ln[1:].strip()
        for ln in diff.splitlines()
        if ln.startswith("-") and not ln.startswith("---")
    ]
    plus = [
        ln[1:].strip()
        for ln in diff.splitlines()
        if ln.startswith("+") and not ln.startswith("+++")
    ]
    return f"{' '.join(minus)}  ->  {' '.join(plus)}"


def digest(spec: str) -> str:
    """The first 12 hex digits of the sha256 of a test function's source (``path::name``;
    ``path::Class::name`` for a method), or ``missing`` if there is no such test."""
    path, _, name = spec.partition("::")
    file = Path(path)
    if not file.is_file():
        return "missing"
    source = file.read_text()
    nodes: list[ast.AST] = list(ast.parse(source).body)
    for part in name.split("::"):
        found = [
            n
            for n in nodes
            if isinstance(n, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef)
            and n.name == part
        ]
        if not found:
            return "missing"
        node = found[0]
        nodes = list(getattr(node, "body", []))
    text = ast.get_source_segment(source, node) or ""
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def collect() -> dict[str, Any]:
    """The verdicts of the mutmut run in the working directory: per module, the status of
    every mutant that ran (and how many it has), each survivor's one-line change."""
    from mutmut.__main__ import SourceFileMutationData, walk_mutatable_files
    from mutmut.mutation.diff_apply import get_diff_for_mutant
    from mutmut.stats import status_by_exit_code

    modules = []
    for path in walk_mutatable_files():
        data = SourceFileMutationData(path=path)
        data.load()
        if not data.exit_code_by_key:
            continue
        ran: dict[str, str] = {}
        changes: dict[str, str] = {}
        for name, code in sorted(data.exit_code_by_key.items()):
            if code is None:
                continue  # not in this run (the kernel pass's sample)
            status = status_by_exit_code[code]
            ran[name] = status
            if status not in KILLED:
                changes[name] = change_of(get_diff_for_mutant(name, path=path))
        modules.append(
            {
                "module": str(path).removeprefix("mutants/"),
                "mutants": len(data.exit_code_by_key),
                "status": ran,
                "changes": changes,
            }
        )
    return {"modules": modules}


def collect_in(directory: Path) -> dict[str, Any]:
    done = subprocess.run(
        [sys.executable, str(Path(__file__).resolve()), "--collect"],
        cwd=directory,
        capture_output=True,
        text=True,
        check=True,
    )
    result: dict[str, Any] = json.loads(done.stdout)
    return result


def timeout_multiplier() -> float:
    """The reference pass's ``timeout_multiplier`` (pyproject.toml's ``[tool.mutmut]``)."""
    table = tomllib.loads(Path("pyproject.toml").read_text())["tool"]["mutmut"]
    return float(table["timeout_multiplier"])


def interval(k: int, n: int) -> tuple[float, float]:
    """The exact (Clopper-Pearson) 95% interval of a proportion k / n."""
    from scipy.stats import binomtest

    ci = binomtest(k, n).proportion_ci(confidence_level=0.95, method="exact")
    return float(ci.low), float(ci.high)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--seconds", type=int, default=None, help="the run's wall time")
    ap.add_argument("--kernel-seconds", type=int, default=None, help="the kernel pass's")
    ap.add_argument("--total-seconds", type=int, default=None, help="the three passes'")
    ap.add_argument("--note", default=None, help="a paragraph on how this run was made")
    ap.add_argument("--mode", default="fresh", help="fresh (every mutant), fast or resume")
    ap.add_argument("--collect", action="store_true", help="print this directory's verdicts")
    ap.add_argument("--digest", default=None, help="print a test's digest (path::name)")
    args = ap.parse_args()
    if args.collect:
        json.dump(collect(), sys.stdout)
        return 0
    if args.digest is not None:
        print(digest(args.digest))
        return 0
    argued = tomllib.loads(EQUIVALENT.read_text()) if EQUIVALENT.is_file() else {}
    passes = [("reference", collect_in(Path(".")))]
    if (KERNEL_PASS / "mutants").is_dir():
        passes.append(("kernels", collect_in(KERNEL_PASS)))
    rows = []
    timeouts = 0
    survivors: list[tuple[str, str, str, str | None]] = []
    used = set()
    for pass_name, found in passes:
        for mod in found["modules"]:
            counts: Counter[str] = Counter()
            for name, status in mod["status"].items():
                if status in KILLED:
                    counts["killed"] += 1
                    timeouts += status == "timeout"
                    continue
                change = mod["changes"][name]
                entry = argued.get(name)
                why = None
                if entry is not None and entry.get("change") == change:
                    proof = entry.get("proof")
                    if proof is None or digest(proof) == entry.get("digest"):
                        why = entry["why"] + (f" (proved by `{proof}`)" if proof else "")
                if why is not None:
                    counts["equivalent"] += 1
                    used.add(name)
                else:
                    counts[status] += 1
                survivors.append((name, status, change, why))
            ran = sum(counts.values())
            live = ran - counts["equivalent"]
            score = counts["killed"] / live if live else 1.0
            rows.append((pass_name, mod["module"], mod["mutants"], ran, counts, score, live))
    out = sys.stdout.write
    out("# Mutation testing of the science core\n\n")
    when = datetime.date.today().isoformat()
    ref_time = (
        f", {PASSES.get(args.mode, args.mode)}: the reference pass {args.seconds} s on 2 cores"
        if args.seconds is not None
        else ""
    )
    if args.total_seconds is not None:
        ref_time += f", the whole run {args.total_seconds} s ({args.total_seconds / 60:.0f} min)"
    out(
        "Generated by `.ci/mutation` (mutmut 3.10.0) on "
        f"{when}{ref_time}. A mutant is one small change of the code (an operator, a "
        "number, a name, an argument); it is *killed* when a test of the fast tier fails on "
        "it. The score is killed / (run - equivalent); an equivalent mutant is argued in one "
        "line in `docs/mutation_equivalent.toml` (the argument is void once the code under "
        "it changes, or once the test it names as its proof changes). Target (issues 23 "
        f"and 35): at least {TARGET:.0%} in every module.\n\n"
        "Two passes. **Reference**: every mutant of the modules in `pyproject.toml`'s "
        "`[tool.mutmut]`, the compiled kernels as they run. **Kernels**: the compiled "
        "kernels' own source (`.ci/mutation_kernels.toml`): mutmut's trampolines cannot be "
        "compiled, so this pass runs the source as Python (`NUMBA_DISABLE_JIT=1`, held to "
        "the reference by `tests/kernels/test_python_source.py`) and, at Python speed, a "
        "seeded sample of each module's mutants (`.ci/mutation_sample.py`); its score is "
        "given with its exact 95% interval"
        + (f" ({args.kernel_seconds} s on 2 cores)" if args.kernel_seconds else "")
        + ".\n\n"
    )
    if args.note:
        out(f"**This run.** {args.note}\n\n")
    if args.mode == "fast":
        out(
            "**This is the fast tier** (`.ci/mutation --fast`): the reference pass too ran a "
            "seeded sample of each module's mutants (every mutant of a module with fewer), "
            "so each sampled module's score has its interval; the constants pass did not "
            "run. The full run's report replaces this one.\n\n"
        )
    out("| pass | module | mutants | run | killed | equivalent | survived | score | target |\n")
    out("|---|---|---|---|---|---|---|---|---|\n")
    ok = True
    for pass_name, mod, total, ran, c, score, live in rows:
        sampled = ran < total
        if sampled and pass_name == "reference" and args.mode != "fast":
            # a reference pass stopped before the end: mutmut runs the mutants in its own
            # order (by their tests' time), so those run are no random sample
            shown = f"{100 * score:.1f}% of those run"
            verdict = "**incomplete**"
        elif sampled and live:
            lo, hi = interval(c["killed"], live)
            shown = f"{100 * score:.1f}% ({100 * lo:.0f}-{100 * hi:.0f}%)"
            met = lo >= TARGET
            verdict = "met" if met else ("**not met**" if hi < TARGET else "open")
        else:
            shown = f"{100 * score:.1f}%"
            met = score >= TARGET
            verdict = "met" if met else "**not met**"
        ok &= verdict != "**not met**"
        not_killed = ran - c["killed"] - c["equivalent"]
        out(
            f"| {pass_name} | `{mod}` | {total} | {ran} | {c['killed']} | {c['equivalent']} | "
            f"{not_killed} | {shown} | {verdict} |\n"
        )
    all_ran = sum(r[3] for r in rows)
    all_killed = sum(r[4]["killed"] for r in rows)
    all_eq = sum(r[4]["equivalent"] for r in rows)
    out(
        f"\nIn all: {all_ran} mutants run, {all_killed} killed ({timeouts} of them by a "
        "timeout: the tests ran past mutmut's limit, timeout_multiplier "
        f"{timeout_multiplier()}: an endless loop "
        f"or a stalled integrator), {all_eq} equivalent, "
        f"{all_ran - all_killed - all_eq} not killed: "
        f"{100 * all_killed / max(all_ran - all_eq, 1):.1f}%. A sampled module's verdict is "
        "*met* when its interval lies above the target, *open* when it straddles it; a "
        "reference module is *incomplete* when the pass was stopped before all its mutants "
        "ran (then its score covers only those, in mutmut's order, not a random sample).\n"
    )
    unargued = [s for s in survivors if s[3] is None]
    out(f"\n## Not killed and not argued equivalent ({len(unargued)})\n\n")
    for name, status, change, _ in unargued:
        out(f"- `{name}` ({status}): `{change}`\n")
    out(f"\n## Equivalent mutants ({len(survivors) - len(unargued)})\n\n")
    for name, _, change, why in survivors:
        if why is not None:
            out(f"- `{name}`: `{change}`: {why}\n")
    if CONSTANTS.is_file():
        found = json.loads(CONSTANTS.read_text())
        rows_c = found["constants"]
        caught = sum(r["caught"] for r in rows_c)
        out(
            f"\n## Named constants ({caught} of {len(rows_c)} caught)\n\n"
            "mutmut mutates code inside functions only; `.ci/mutation_constants.py` changes "
            "each named numeric constant and class-level default of the reference pass's "
            "modules (an integer n -> n + 1, a float x -> x + 1, a bound of 100 or more "
            "doubled) and runs its module's tests and the heading's one-step spread on it "
            f"(unchanged: {found['clean_seconds']:.0f} s in all). An argued survivor is keyed "
            "`constant:MODULE:NAME` in `docs/mutation_equivalent.toml`.\n\n"
            "| module | constant | change | verdict |\n|---|---|---|---|\n"
        )
        for r in rows_c:
            key = f"constant:{r['module']}:{r['name']}"
            entry = argued.get(key)
            if r["caught"]:
                verdict = f"caught by `{r['by']}`"
            elif (
                entry is not None
                and entry.get("change") == r["change"]
                and (entry.get("proof") is None or digest(entry["proof"]) == entry.get("digest"))
            ):
                used.add(key)
                proof = entry.get("proof")
                verdict = f"equivalent: {entry['why']}" + (
                    f" (proved by `{proof}`)" if proof else ""
                )
            else:
                verdict = "**survived**"
                ok = False
            out(f"| `{r['module']}` | `{r['name']}` | `{r['change']}` | {verdict} |\n")
    stale = sorted(set(argued) - used)
    if stale:
        out(f"\n## Arguments that no longer match a surviving mutant ({len(stale)})\n\n")
        for name in stale:
            out(f"- `{name}`\n")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
