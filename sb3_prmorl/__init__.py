"""sb3-prmorl: policy-regularized offline multi-objective RL for Stable-Baselines3.

Importing the package registers the vector-reward MuJoCo env ids (``MO-HalfCheetah-v2``, ...) with Gymnasium.
"""

from sb3_prmorl import envs  # noqa: F401  (registers the env ids)
from sb3_prmorl.adaptation import BCWeightTable, adapt_bc_weights
from sb3_prmorl.data import DatasetError, MODataset
from sb3_prmorl.data.loading import load_dataset
from sb3_prmorl.evaluation import ParetoFrontCallback, ParetoFrontResult, evaluate_pareto_front
from sb3_prmorl.policies import CVAEPolicy, DiffusionPolicy, MSEPolicy
from sb3_prmorl.prmorl import PRMORL
from sb3_prmorl.version import __version__

__all__ = [
    "PRMORL",
    "BCWeightTable",
    "CVAEPolicy",
    "DatasetError",
    "DiffusionPolicy",
    "MODataset",
    "MSEPolicy",
    "ParetoFrontCallback",
    "ParetoFrontResult",
    "__version__",
    "adapt_bc_weights",
    "evaluate_pareto_front",
    "load_dataset",
]
