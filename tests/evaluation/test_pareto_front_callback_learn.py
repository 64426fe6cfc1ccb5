"""ParetoFrontCallback runs inside PRMORL.learn every eval_freq gradient steps, logs, and saves the best model."""

import numpy as np
from stable_baselines3.common.logger import configure

import sb3_prmorl.envs  # noqa: F401  (registers the ids)
from sb3_prmorl.callbacks import ParetoFrontCallback
from sb3_prmorl.prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs
from tests._data_helpers import random_dataset


def test_callback_in_learn(tmp_path):
    dataset = random_dataset(lengths=(20, 20), obs_dim=17, act_dim=6)
    dataset.env_id = "MO-HalfCheetah-v2"
    model = PRMORL("MSEPolicy", dataset=dataset, batch_size=8, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    model.set_logger(configure(str(tmp_path), ["csv"]))
    callback = ParetoFrontCallback(
        preferences=np.array([[0.0, 1.0], [1.0, 0.0]]),
        eval_freq=3,
        n_episodes=1,
        max_steps=3,
        best_model_save_path=tmp_path / "best",
        verbose=0,
    )
    model.learn(total_timesteps=6, callback=callback)
    assert [step for step, _ in callback.history] == [3, 6]
    assert callback.best_result is not None
    header = (tmp_path / "progress.csv").read_text().splitlines()[0].split(",")
    assert {"eval/hypervolume", "eval/sparsity", "eval/expected_utility"} <= set(header)
    # The best model is a loadable PRMORL zip, and nothing temporary is left beside it.
    assert [p.name for p in (tmp_path / "best").iterdir()] == ["best_model.zip"]
    loaded = PRMORL.load(tmp_path / "best" / "best_model.zip")
    assert loaded.n_objectives == 2
