"""The manual's generated pages cover what the code accepts, the docstrings use no
markup the docs site would show raw, and the README stays a landing page whose example
runs and whose commands parse (issue 38)."""

from __future__ import annotations

import argparse
import re
import shlex
from pathlib import Path

import pytest

from bvphys.cli.parser import build_parser
from bvphys.cli.reference import cli_reference, option_strings
from bvphys.io.scenario import TOP_KEYS
from bvphys.io.scenario_doc import TABLES, TOP_VALUES, documented_keys, scenario_reference

ROOT = Path(__file__).resolve().parents[2]
README = ROOT / "README.md"


def _sections(page: str) -> dict[str, str]:
    parts = re.split(r"^## ", page, flags=re.M)
    return {p.split("\n", 1)[0].strip(): p for p in parts[1:]}


def test_every_cli_option_is_on_the_generated_page() -> None:
    sections = _sections(cli_reference())
    for command, options in option_strings().items():
        section = sections[f"bvphys {command}"]
        for opt in options:
            if opt in ("-h", "--help"):
                continue
            assert f"`{opt}" in section, f"{command} {opt} missing from the CLI page"


def test_the_cli_page_catches_a_missing_option(monkeypatch: pytest.MonkeyPatch) -> None:
    """Planted twin: an option the page generator skips is reported."""
    from bvphys.cli import reference

    real = reference._rows

    def drop_seed(parser: argparse.ArgumentParser):  # type: ignore[no-untyped-def]
        return (row for row in real(parser) if "--seed" not in row)

    monkeypatch.setattr(reference, "_rows", drop_seed)
    sections = _sections(reference.cli_reference())
    assert "`--seed" not in sections["bvphys run"]


def test_every_scenario_key_is_on_the_generated_page() -> None:
    page = scenario_reference()
    sections = _sections(page)
    for table, keys in documented_keys().items():
        section = sections[f"[{table}]"]
        for key in keys:
            shown = "(other keys)" if (table, key) == ("controllers.NAME", "params") else key
            assert f"| `{shown}` |" in section, f"{table}.{key} missing"
    for key in TOP_KEYS:
        assert f"| `{key}` |" in sections["Top level"], key
    tables = {name.split(" ")[0].split(".")[0] for name, _ in TABLES}
    assert TOP_KEYS - set(TOP_VALUES) <= tables, "a top-level table without its section"


def test_scenario_page_bounds_come_from_the_loader() -> None:
    """The bounds column is what the loader refuses: sigma >= 0 and finite, h > 0."""
    sections = _sections(scenario_reference())
    sigma = next(r for r in sections["[noise]"].splitlines() if r.startswith("| `sigma`"))
    h = next(r for r in sections["[sim]"].splitlines() if r.startswith("| `h`"))
    assert "| >= 0, <= 1000 |" in sigma
    assert "| > 0," in h


ROLE = re.compile(r":(?:py:)?(?:func|class|mod|meth|attr|data|obj|exc|ref):`")


def test_no_sphinx_roles_in_the_package_docstrings() -> None:
    """mkdocstrings renders Markdown: a Sphinx role would be shown raw on the page."""
    hits = [
        f"{p.relative_to(ROOT)}:{i}"
        for p in sorted((ROOT / "bvphys").rglob("*.py"))
        for i, line in enumerate(p.read_text().splitlines(), 1)
        if ROLE.search(line) and "re.sub" not in line and "ROLE" not in line
    ]
    assert not hits, hits[:10]


def test_the_role_check_sees_a_role() -> None:
    assert ROLE.search("see :func:`simulate`") and ROLE.search(":class:`~bvphys.World`")


def test_readme_is_a_landing_page() -> None:
    text = README.read_text()
    lines = text.splitlines()
    assert len(lines) <= 200
    first = [ln for ln in lines[:8] if ln.startswith("python3 -m venv")]
    assert len(first) == 2 and "bvphys run" in first[0] and "pytest" in first[1]
    assert "../shared" not in text
    for target in re.findall(r"\]\(([^)#]+)\)", text):
        if not target.startswith("http"):
            assert (ROOT / target).exists(), f"README links to a missing {target}"


def _blocks(lang: str) -> list[str]:
    return re.findall(rf"```{lang}\n(.*?)```", README.read_text(), flags=re.S)


def test_readme_shell_commands_parse() -> None:
    """Every ``bvphys ...`` line of the README's shell blocks is accepted by the parser
    (parsed, not run: the options and their values exist)."""
    parser = build_parser()
    seen = 0
    for block in _blocks("bash"):
        for line in block.splitlines():
            line = line.split("#")[0].strip()
            if line.startswith("bvphys "):
                parser.parse_args(shlex.split(line)[1:])
                seen += 1
    assert seen >= 4


def test_readme_python_example_runs(capsys: pytest.CaptureFixture[str]) -> None:
    (block,) = _blocks("python")
    exec(compile(block, "README.md", "exec"), {})  # noqa: S102 - the README's own example
    out = capsys.readouterr().out
    assert "(161, 1000, 3)" in out and "success %" in out


def test_every_export_is_in_the_api_reference() -> None:
    import bvphys
    from bvphys.cli.reference import api_reference, documented_modules

    pages = documented_modules(ROOT / "docs" / "reference")
    page = api_reference(pages)
    for name in set(bvphys.__all__) - {"__version__"}:
        assert f"[`{name}`](" in page, name
        module = dict(bvphys._EXPORTS).get(name, "bvphys.errors")
        assert module in pages or f"::: {module}.{name}" in page, f"{name} documented nowhere"
    assert "evaluate" in bvphys.__all__ and "bvphys.analysis.evaluate" in pages


@pytest.mark.parametrize("page", ["swarms.md", "backends.md"])
def test_the_manuals_python_examples_run(page: str, capsys: pytest.CaptureFixture[str]) -> None:
    """Every Python block of these pages runs as written (issue 37's pages)."""
    text = (ROOT / "docs" / page).read_text()
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    for i, block in enumerate(blocks):
        exec(compile(block, f"{page}[{i}]", "exec"), {"__name__": "__main__"})  # noqa: S102


def test_every_docs_page_shell_command_parses() -> None:
    """Every ``bvphys ...`` line of the docs site's shell blocks (continuation lines
    joined) is accepted by the parser, as the README's are; 35 lines on 2026-12-25, so
    at least 30 are seen (a pattern that matched none would pass vacuously)."""
    parser = build_parser()
    seen = 0
    for page in sorted((ROOT / "docs").rglob("*.md")):
        for block in re.findall(r"```(?:bash|sh)\n(.*?)```", page.read_text(), flags=re.S):
            for line in block.replace("\\\n", " ").splitlines():
                line = line.split(" #")[0].strip()
                if line.startswith("bvphys "):
                    parser.parse_args(shlex.split(line)[1:])
                    seen += 1
    assert seen >= 30
