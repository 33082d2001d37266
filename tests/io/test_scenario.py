import numpy as np
import pytest

from bvphys.errors import BvphysError
from bvphys.io.scenario import builtin_names, load_scenario, parse_scenario


def test_defaults_are_the_paper():
    sc = parse_scenario({})
    assert sc.world.vehicle.delta == 0.1
    assert sc.world.vehicle.wheelbase == 0.045
    assert sc.sim.h == 0.05
    assert sc.world.stimulus.is_paper_default
    assert sc.training.iterations == 500 and sc.training.episodes == 330


def test_builtin_scenarios_all_load():
    names = builtin_names()
    assert "paper/table1_naive" in names and "default" in names
    for name in names:
        load_scenario(name)


def test_overrides_and_sources():
    sc = parse_scenario(
        {
            "noise": {"sigma": 0.05, "form": "proportional"},
            "stimulus": {"sources": [{"centre": [1.0, 0.0]}, {"centre": [-1.0, 0.0], "g0": 2}]},
            "obstacles": [{"type": "circle", "centre": [1, 1], "radius": 0.2}],
            "arena": {"half_width": 3.0, "half_height": 2.0},
        }
    )
    assert sc.world.noise.sigma == 0.05
    assert len(sc.world.stimulus.sources) == 2
    assert len(sc.world.obstacles) == 5  # circle + 4 arena walls
    assert sc.world.stimulus.value(np.array(1.0), np.array(0.0)) > 4.0


@pytest.mark.parametrize(
    "doc, fragment",
    [
        ({"bogus": 1}, "unknown key 'bogus'"),
        ({"noise": {"sigmaa": 0.1}}, "unknown key noise.sigmaa"),
        ({"noise": {"sigma": -0.1}}, "noise.sigma must be >= 0"),
        ({"noise": {"sigma": "high"}}, "noise.sigma must be a number"),
        ({"sim": {"h": 0.0}}, "sim.h must be a positive"),
        ({"sim": {"backend": "gpu"}}, "sim.backend"),
        ({"experiment": {"kind": "dance"}}, "kind must be one of"),
        ({"experiment": {"sigmas": [0.1, -0.2]}}, "sigmas must be >= 0"),
        ({"experiment": {"start": [1, 2]}}, "3 entries"),
        ({"experiment": {"controllers": ["rbf"]}}, "no \\[controllers.rbf\\]"),
        ({"format_version": 99}, "newer than this bvphys"),
        ({"obstacles": [{"type": "segment", "a": [0, 0], "b": [0, 0]}]}, "degenerate segment"),
        ({"obstacles": [{"type": "blob"}]}, "type must be one of"),
        ({"controllers": {"x": {"type": "rbf"}}}, "exactly one of file"),
        ({"training": {"episodes": 0}}, "training.episodes"),
    ],
)
def test_bad_scenarios_are_rejected_with_the_key(doc, fragment):
    with pytest.raises(BvphysError, match=fragment):
        parse_scenario(doc)


def test_errors_name_the_file(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text("[noise]\nsigma = -1\n")
    with pytest.raises(BvphysError, match=str(p)):
        load_scenario(p)
    p.write_text("[noise\n")
    with pytest.raises(BvphysError, match="not valid TOML"):
        load_scenario(p)
    with pytest.raises(BvphysError, match="not found"):
        load_scenario(tmp_path / "missing.toml")
