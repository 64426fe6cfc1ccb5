"""Whether a model acts with a w_bc input is what its class says by ``takes_bc_weight``, not what its signature
suggests."""

import numpy as np
import pytest

from sb3_prmorl import PRMORL
from sb3_prmorl.adaptation import fixed_bc_weights
from sb3_prmorl.baselines import BCP, MOCQL, MORvS
from sb3_prmorl.bc_weights import takes_bc_weights
from sb3_prmorl.rollout import episode_seeds, rollout_preferences
from sb3_prmorl.toy import TOY_ENV_ID, ScriptedModel

PREFERENCES = np.array([[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]])


class SaysNoWeight(ScriptedModel):
    """A model whose ``predict_batch`` has a ``bc_weights`` parameter, but whose class says it takes none."""

    takes_bc_weight = False

    def __init__(self) -> None:
        super().__init__()
        self.given: list[object] = []

    def predict_batch(self, observations, preferences, bc_weights=None, deterministic=True):
        self.given.append(bc_weights)
        return np.zeros(np.shape(preferences), dtype=np.float32)  # the toy env acts in one dimension an objective


def test_the_algorithms_say_whether_they_take_w_bc() -> None:
    assert PRMORL.takes_bc_weight is True
    assert (BCP.takes_bc_weight, MORvS.takes_bc_weight, MOCQL.takes_bc_weight) == (False, False, False)


def test_a_class_that_says_false_gets_no_w_bc_whatever_its_signature() -> None:
    model = SaysNoWeight()
    assert not takes_bc_weights(model)
    seeds = episode_seeds(0, len(PREFERENCES), 1)[:, 0]
    rollout_preferences(model, TOY_ENV_ID, PREFERENCES, np.full(len(PREFERENCES), 0.5), seeds)
    assert model.given and all(given is None for given in model.given)
    with pytest.raises(ValueError, match="no behaviour-cloning weight input"):
        fixed_bc_weights(model, PREFERENCES)


def test_the_class_decides_not_an_instance_attribute() -> None:
    model = ScriptedModel()
    assert takes_bc_weights(model)
    model.takes_bc_weight = False  # what a model file could set: the class still says
    assert takes_bc_weights(model)
