"""learn calls SB3 callbacks once per gradient step; CheckpointCallback and the progress bar work unchanged."""

from stable_baselines3.common.callbacks import BaseCallback, CheckpointCallback

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


class CountingCallback(BaseCallback):
    def __init__(self, stop_at=None):
        super().__init__()
        self.steps = []
        self.stop_at = stop_at

    def _on_step(self):
        self.steps.append(self.num_timesteps)
        return self.stop_at is None or self.num_timesteps < self.stop_at


def make_model():
    return PRMORL(
        "MSEPolicy", dataset=tradeoff_dataset(100), batch_size=16, policy_kwargs=small_policy_kwargs("MSEPolicy")
    )


def test_callback_per_gradient_step_and_early_stop(tmp_path):
    model = make_model()
    counter = CountingCallback()
    model.learn(12, callback=[counter, CheckpointCallback(5, str(tmp_path), name_prefix="ckpt")], progress_bar=True)
    assert counter.steps == list(range(1, 13))
    assert sorted(p.name for p in tmp_path.glob("ckpt_*.zip")) == ["ckpt_10_steps.zip", "ckpt_5_steps.zip"]
    PRMORL.load(tmp_path / "ckpt_10_steps.zip")

    stopper = CountingCallback(stop_at=4)
    model.learn(10, callback=stopper)
    assert model.num_timesteps == 4
