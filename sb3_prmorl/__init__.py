"""sb3-prmorl: policy-regularized offline multi-objective RL for Stable-Baselines3."""

from sb3_prmorl.data import DatasetError, MODataset
from sb3_prmorl.policies import CVAEPolicy, DiffusionPolicy, MSEPolicy
from sb3_prmorl.prmorl import PRMORL
from sb3_prmorl.version import __version__

__all__ = ["PRMORL", "CVAEPolicy", "DatasetError", "DiffusionPolicy", "MODataset", "MSEPolicy", "__version__"]
