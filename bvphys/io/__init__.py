"""Files and settings: scenarios (TOML into frozen dataclasses), training settings,
controller files, atomic file writing, progress output.

``mapping`` (TOML tables to dataclasses, unknown keys refused), ``scenario``
(`load_scenario`), ``training`` (``[training]`` and the presets), ``controllers``
(controller JSON files, controllers by name), ``files`` (atomic writes, JSON, CSV),
``progress`` (progress bars). Sits above ``sim`` (it checks backend names against the
registry) and below ``analysis``.
"""

from bvphys.io.controllers import build_controller, load_controller
from bvphys.io.scenario import Scenario, load_scenario, parse_scenario
from bvphys.io.training import PRESETS, TrainParams, train_params

__all__ = [
    "PRESETS",
    "Scenario",
    "TrainParams",
    "build_controller",
    "load_controller",
    "load_scenario",
    "parse_scenario",
    "train_params",
]
