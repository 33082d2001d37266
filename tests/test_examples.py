"""The examples that regenerate the README's learnt numbers run, on budgets of seconds.

(`examples/sb3_ppo.py` is tested with the environments, `tests/envs/test_sb3.py`.)
"""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from bvphys.io.files import write_json
from bvphys.model.controllers import LinearController
from examples import cross_backend, ladder_extras, training_seeds


def test_training_seeds_trains_judges_and_keeps_a_seed(tmp_path: Path) -> None:
    """One seed of the filtered recipe (a few seconds with the kernels): its success
    rates are fractions, its learnt tau is printed, its controller is kept."""
    seed, tau, rates = training_seeds.one_seed("train/sigma_0.1_filtered", 0, 200, True, tmp_path)
    assert seed == 0 and 0.05 < float(tau) < 20
    assert len(rates) == 3 and all(0.0 <= r <= 1.0 for r in rates)
    assert rates[2] == 1.0  # sigma = 0: the filtered controller reaches the source
    kept = json.loads((tmp_path / "seed0.json").read_text())
    assert kept["type"] == "rbf" and kept["filter"]["tau"] == pytest.approx(float(tau), abs=5e-3)


def test_cross_backend_gap_prints_both_backends_with_and_without_clipping(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path = tmp_path / "naive.json"
    write_json(path, LinearController().to_json())
    cross_backend.main(["gap", str(path), "--vehicles", "100"])
    lines = capsys.readouterr().out.strip().splitlines()
    assert [("clip True" in ln, "clip False" in ln) for ln in lines] == [
        (True, False),
        (False, True),
    ]
    pattern = r"success kinematic [\d.]+% sde [\d.]+% \(difference [-+][\d.]+, paired SE [\d.]+\)"
    assert all(re.search(pattern, ln) for ln in lines), lines


def test_ladder_extras_says_when_a_folder_has_no_controllers(tmp_path: Path) -> None:
    with pytest.raises(SystemExit, match="no trend controllers at sigma 0.1"):
        ladder_extras.main(["starts", str(tmp_path)])


def test_swarm_ppo_judges_a_policy_on_both_rings() -> None:
    """The swarm example's judgement runs (an untrained policy: the numbers are rates)."""
    pytest.importorskip("stable_baselines3")
    pytest.importorskip("torch")
    from stable_baselines3 import PPO

    from bvphys.envs.swarm_sb3 import SwarmSB3VecEnv
    from examples import swarm_ppo

    model = PPO("MlpPolicy", SwarmSB3VecEnv(1, n_vehicles=2, **swarm_ppo.SETTINGS), seed=0,
                device="cpu")  # fmt: skip
    for _, _, ring in swarm_ppo.JUDGED[::3]:
        row = swarm_ppo.judge(model, 2, 1, ring, episodes=1)
        assert row["vehicles"] == 2 and 0.0 <= row["success"] <= 1.0 and row["ring"] == list(ring)
