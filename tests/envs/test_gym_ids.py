"""The env id resolves without importing bvphys.envs first (Gymnasium's ``module:id``
form), and Gymnasium's own `AutoresetMode` is accepted (issue 38)."""

from __future__ import annotations

import subprocess
import sys


def test_the_id_with_its_module_needs_no_import() -> None:
    code = (
        "import gymnasium as gym\n"
        "env = gym.make('bvphys.envs:bvphys/Braitenberg3a-v0')\n"
        "print(type(env.unwrapped).__name__)\n"
    )
    got = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert got.stdout.strip() == "BraitenbergEnv"


def test_gymnasium_autoreset_mode_is_accepted() -> None:
    import gymnasium as gym
    from gymnasium.vector import AutoresetMode

    import bvphys.envs  # noqa: F401 - registers the id

    venv = gym.make_vec(
        "bvphys/Braitenberg3a-v0",
        4,
        vectorization_mode="vector_entry_point",
        autoreset_mode=AutoresetMode.SAME_STEP,
    )
    assert venv.metadata["autoreset_mode"] == AutoresetMode.SAME_STEP
