"""sb3-prmorl: policy-regularized offline multi-objective RL for Stable-Baselines3.

Importing the package registers the vector-reward MuJoCo env ids (``MO-HalfCheetah-v2``, ...) with Gymnasium.
"""

from sb3_prmorl.acting_range import choose_acting_range
from sb3_prmorl.adaptation import adapt_bc_weights
from sb3_prmorl.baselines import BCP, MOCQL, MORvS
from sb3_prmorl.bc_weights import BCWeightTable
from sb3_prmorl.callbacks import ParetoFrontCallback
from sb3_prmorl.data import (
    DatasetError,
    MODataset,
    collect_d4morl,
    collect_mosb,
    embedded_dataset_path,
    load_dataset,
    save_dataset,
)
from sb3_prmorl.envs import make_env, register_envs
from sb3_prmorl.evaluation import ParetoFrontResult, evaluate_pareto_front
from sb3_prmorl.metrics import (
    expected_utility,
    expected_utility_max,
    hypervolume,
    maximum_utility_loss,
    non_dominated,
    pareto_front,
    sparsity,
)
from sb3_prmorl.paper import PAPER_SETTINGS, paper_settings
from sb3_prmorl.policies import CVAEPolicy, DiffusionPolicy, FlowPolicy, MSEPolicy
from sb3_prmorl.prmorl import PRMORL
from sb3_prmorl.rollout import EpisodeBatch, run_episodes
from sb3_prmorl.version import __version__

__all__ = [
    "BCP",
    "MOCQL",
    "PAPER_SETTINGS",
    "PRMORL",
    "MORvS",
    "BCWeightTable",
    "CVAEPolicy",
    "DatasetError",
    "DiffusionPolicy",
    "EpisodeBatch",
    "FlowPolicy",
    "MODataset",
    "MSEPolicy",
    "ParetoFrontCallback",
    "ParetoFrontResult",
    "__version__",
    "adapt_bc_weights",
    "choose_acting_range",
    "collect_d4morl",
    "collect_mosb",
    "embedded_dataset_path",
    "evaluate_pareto_front",
    "expected_utility",
    "expected_utility_max",
    "hypervolume",
    "load_dataset",
    "make_env",
    "maximum_utility_loss",
    "paper_settings",
    "non_dominated",
    "pareto_front",
    "register_envs",
    "run_episodes",
    "save_dataset",
    "sparsity",
]
