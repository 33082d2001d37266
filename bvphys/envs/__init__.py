"""Gymnasium environments: ``bvphys/Braitenberg3a-v0`` (single and vector).

Importing this package registers the id. Never imports ``learn``, ``experiments`` or
``cli``.
"""

from bvphys.envs.braitenberg import (
    ENV_ID,
    BraitenbergEnv,
    BraitenbergVectorEnv,
    InvalidActionError,
    register,
)
from bvphys.envs.params import EnvParams

register()

__all__ = [
    "ENV_ID",
    "BraitenbergEnv",
    "BraitenbergVectorEnv",
    "EnvParams",
    "InvalidActionError",
    "register",
]
