"""Learning the connection function: the SPSA + Adam optimiser (``spsa``), the trainer
with its checkpoints and bit-identical resume (``trainer``), and sweeps over sigma x seed
on any executor (``sweep``). Imports ``analysis`` and below; never plots."""

from bvphys.learn.spsa import Adam, perturbations, spsa_gradient
from bvphys.learn.trainer import Trainer, train_or_load

__all__ = ["Adam", "Trainer", "perturbations", "spsa_gradient", "train_or_load"]
