"""choose_acting_range: the mode with the higher utility beyond the data's range wins, from rollouts there only."""

import numpy as np
import pytest
import torch as th

from sb3_prmorl import PRMORL, MODataset, choose_acting_range
from sb3_prmorl.acting_range import beyond_data_range
from sb3_prmorl.preferences import clip_preferences
from sb3_prmorl.rollout import run_episodes
from sb3_prmorl.toy import TOY_ENV_ID, ScriptedModel, small_policy_kwargs
from tests._counting import count_rollouts

DATA_RANGE = [[0.3, 0.3], [0.7, 0.7]]


class RangeModel(ScriptedModel):
    """
    Acts ``a = 2 w - 1`` (the better the larger each objective's weight) at the preferences of its "data"; beyond
    them it extrapolates well (the same rule) or badly (the opposite action). Acting within the range clips the
    preference first, as PRMORL does.
    """

    def __init__(self, extrapolates_well: bool) -> None:
        super().__init__()
        self.extrapolates_well = extrapolates_well
        self.data_preference_range = DATA_RANGE
        self.act_within_data_preferences = False

    def action(self, preferences: np.ndarray, bc_weights: np.ndarray) -> np.ndarray:
        if self.act_within_data_preferences:
            low, high = (th.tensor(bound) for bound in DATA_RANGE)
            preferences = clip_preferences(th.as_tensor(preferences, dtype=th.float32), low, high).numpy()
        action = 2.0 * preferences - 1.0
        if not self.extrapolates_well:
            beyond = beyond_data_range(preferences, DATA_RANGE)
            action[beyond] = -action[beyond]
        return action


def test_beyond_data_range_is_the_outside_of_the_box():
    prefs = np.array([[0.0, 1.0], [0.29, 0.71], [0.3, 0.7], [0.5, 0.5], [0.7, 0.3], [0.75, 0.25]])
    np.testing.assert_array_equal(beyond_data_range(prefs, DATA_RANGE), [True, True, False, False, False, True])


@pytest.mark.parametrize("extrapolates_well", [True, False])
def test_the_mode_with_the_higher_utility_is_kept(monkeypatch, extrapolates_well):
    sizes = count_rollouts(monkeypatch)
    model = RangeModel(extrapolates_well)
    model.act_within_data_preferences = extrapolates_well  # start in the worse mode
    prefs = np.array([[0.0, 1.0], [0.5, 0.5], [0.9, 0.1]])
    choice = choose_acting_range(model, TOY_ENV_ID, prefs, n_trajectories=4, seed=1)

    assert choice.within_data is (not extrapolates_well)
    assert model.act_within_data_preferences is (not extrapolates_well)
    # Only the two preferences beyond the range are run, in each mode.
    assert choice.n_beyond == 2 and sizes == [2 * 4, 2 * 4]
    # By hand, per step and in expectation over the noise: w . (1 + a) at w = (0, 1) and (0.9, 0.1).
    sign = 1.0 if extrapolates_well else -1.0
    given = np.mean([1.0 + sign * 1.0, 0.9 * (1 + sign * 0.8) + 0.1 * (1 - sign * 0.8)])
    # Within: both act as at the range's corners, (0.3, 0.7) and (0.7, 0.3), scored by their own w.
    within = np.mean([1.0 + 0.4, 0.9 * (1 + 0.4) + 0.1 * (1 - 0.4)])
    np.testing.assert_allclose(choice.utility_as_given / 10, given, atol=0.05)
    np.testing.assert_allclose(choice.utility_within / 10, within, atol=0.05)


def test_nothing_to_choose_inside_the_range(monkeypatch):
    sizes = count_rollouts(monkeypatch)
    model = RangeModel(extrapolates_well=False)
    model.act_within_data_preferences = True
    choice = choose_acting_range(model, TOY_ENV_ID, [[0.4, 0.6], [0.6, 0.4]])
    assert choice.n_beyond == 0 and choice.within_data is True and choice.utility_within is None
    assert model.act_within_data_preferences is True and sizes == []


def test_bad_input_is_refused():
    model = RangeModel(extrapolates_well=True)
    with pytest.raises(ValueError, match="n_trajectories"):
        choose_acting_range(model, TOY_ENV_ID, n_trajectories=0)
    model.data_preference_range = None
    with pytest.raises(ValueError, match="data_preference_range"):
        choose_acting_range(model, TOY_ENV_ID)


def test_a_failed_rollout_leaves_the_mode_as_it_was():
    model = RangeModel(extrapolates_well=True)
    model.act_within_data_preferences = True
    with pytest.raises(Exception, match="ToyMO-v999"):
        choose_acting_range(model, "ToyMO-v999", [[0.0, 1.0]])
    assert model.act_within_data_preferences is True


def test_a_prmorl_model_keeps_its_choice_through_save_and_load(tmp_path):
    rng = np.random.default_rng(0)
    batch = run_episodes(TOY_ENV_ID, lambda obs, idx: rng.uniform(-1, 1, (len(obs), 2)), seeds=range(40), record=True)
    dataset = MODataset.from_trajectories(batch.trajectories, env_id=TOY_ENV_ID)
    model = PRMORL("MSEPolicy", dataset=dataset, batch_size=64, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    model.learn(50)
    choice = model.choose_acting_range(TOY_ENV_ID, [[0.0, 1.0], [1.0, 0.0]], n_trajectories=3)
    assert choice.n_beyond == 2
    assert model.act_within_data_preferences is (choice.utility_within > choice.utility_as_given)
    model.save(tmp_path / "chosen.zip")
    assert PRMORL.load(tmp_path / "chosen.zip").act_within_data_preferences is model.act_within_data_preferences
