"""`bvphys reproduce --quick` end to end: the report has every table and figure."""

import json
import re

import pytest

from bvphys.cli import main
from bvphys.experiments.common import TIDY_COLUMNS
from tests.viz.test_plots import check_png


def test_quick_reproduction(tmp_path, capsys):
    out = tmp_path / "rep"
    assert main(["reproduce", "--quick", "--out", str(out), "--quiet"]) == 0
    md = (out / "report.md").read_text()
    html = (out / "report.html").read_text()
    assert "REDUCED RUN" in md and "REDUCED RUN" in html
    # issue 38: a short summary that names the report; the HTML rendered, no raw markup
    printed = capsys.readouterr().out.splitlines()
    assert len(printed) <= 40 and printed[1].startswith("REDUCED RUN")
    assert any(str(out / "report.md") in line for line in printed)
    assert "**" not in html and "<strong>REDUCED RUN" in html and "<table>" in html
    # the results are tidy: one row per value, with the tables' ids (pandas reads it)
    pd = pytest.importorskip("pandas")
    frame = pd.read_csv(out / "results.csv")
    assert list(frame.columns) == list(TIDY_COLUMNS)
    ids = {t["id"] for t in json.loads((out / "results.json").read_text())["tables"]}
    assert set(frame["table_id"]) == ids and len(ids) >= 20
    t1 = frame[frame["table_id"].str.startswith("table-i-naive-8-s")]
    ours = t1[(t1["column"] == "ours") & (t1["key"] == "sigma=0.0")]
    assert len(ours) == 1 and 3.9 < float(ours["value"].iloc[0]) <= 4.0
    for title in (
        "Table I",
        "Table II",
        "Fig. 2",
        "Fig. 3",
        "Fig. 4",
        "Fig. 5",
        "Frontier",
        "The ladder",
        "A crowd on one source",
        "see each other's light",
    ):
        assert title in md, title
    # every figure is linked and exists, and looks like a figure
    links = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md)
    assert len(links) >= 6
    for link in links:
        check_png(out / link)
    # the numbers parse: each Table I row has paper, ours, diff as numbers
    doc = json.loads((out / "results.json").read_text())
    t1 = [t for t in doc["tables"] if t["title"].startswith("Table I —")]
    assert t1
    for row in t1[0]["rows"]:
        float(row[0]), float(row[1]), float(row[2]), float(row[3])
    verdicts = {c["verdict"] for c in doc["claims"]}
    assert verdicts <= {"supported", "not supported", "not run"}
    assert len(doc["claims"]) >= 10
    assert "not run" not in verdicts
    # issue 23: the verdicts the model itself must give (no trained controller in them):
    # the naive line holds S up to sigma = 0.05 and deteriorates after, as the paper says
    naive = [c for c in doc["claims"] if c["claim"].startswith("Table I: the naive controller")]
    assert naive and all(c["verdict"] == "supported" for c in naive), naive
    # issues 24 and 36: the ladder's seven targets are judged (reduced run: their
    # verdicts on 300)
    ladder = [c for c in doc["claims"] if c["claim"].startswith("Ladder:")]
    assert len(ladder) == 7 and all(c["verdict"] != "not run" for c in ladder)
    # issue 37: Braitenberg's four patterns are judged (reduced run: two worlds of 20)
    swarm = [c for c in doc["claims"] if c["claim"].startswith("Swarm:")]
    assert len(swarm) == 4
    gifs = re.findall(r"\[animation: [^\]]+\]\(([^)]+\.gif)\)", md)
    assert len(gifs) >= 2 and all((out / g).stat().st_size > 0 for g in gifs)


def test_reproduce_bad_output_dir(tmp_path, capsys):
    assert main(["reproduce", "--quick", "--out", "/proc/not-writable", "--quiet"]) == 2
    assert "not writable" in capsys.readouterr().err


def test_newer_format_version_refused(tmp_path, capsys):
    sc = tmp_path / "s.toml"
    sc.write_text('format_version = 2\n[experiment]\nkind = "reproduce"\n')
    assert main(["run", str(sc), "--out", str(tmp_path / "o")]) == 2
    assert "newer than this bvphys" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
