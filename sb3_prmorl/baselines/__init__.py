"""The paper's baselines on the same data, buffer and evaluation as PRMORL: BC(P), MO-CQL and MORvS(P)."""

from sb3_prmorl.baselines.bcp import BCP
from sb3_prmorl.baselines.mocql import MOCQL
from sb3_prmorl.baselines.morvs import MORvS, ReturnToGoBuffer, per_step_returns_to_go
from sb3_prmorl.baselines.policies import BCPolicy, MOCQLPolicy, MORvSPolicy, TanhGaussianActor

__all__ = [
    "BCP",
    "MOCQL",
    "BCPolicy",
    "MOCQLPolicy",
    "MORvS",
    "MORvSPolicy",
    "ReturnToGoBuffer",
    "TanhGaussianActor",
    "per_step_returns_to_go",
]
