"""sb3-prmorl: policy-regularized offline multi-objective RL for Stable-Baselines3."""

from sb3_prmorl.data import DatasetError, MODataset
from sb3_prmorl.version import __version__

__all__ = ["DatasetError", "MODataset", "__version__"]
