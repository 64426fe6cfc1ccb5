"""The critic's layer normalisation: each member's hidden features are normalised with its own scale and shift,
one member alone computes what it computes in the ensemble, the setting survives save/load, and it learns."""

import numpy as np
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.policies import VectorCritic
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset, tradeoff_rewards


def test_hidden_features_are_normalised_per_member_with_its_own_scale_and_shift():
    critic = VectorCritic(5, 2, n_critics=3, net_arch=(16, 16), layer_norm=True)
    with th.no_grad():
        critic.norms[0].weight[1].fill_(2.0)
        critic.norms[0].bias[1].fill_(0.5)
    x = th.randn(8, 5) * 10 + 3
    pre = critic.layers[0](x)  # (members, batch, 16)
    out = critic.norms[0](pre)
    expected = (pre - pre.mean(-1, keepdim=True)) / th.sqrt(pre.var(-1, unbiased=False, keepdim=True) + 1e-5)
    th.testing.assert_close(out[0], expected[0])
    th.testing.assert_close(out[1], 2.0 * expected[1] + 0.5)
    th.testing.assert_close(critic(x, members=slice(1, 2)), critic(x)[1:2])


def test_without_layer_norm_the_critic_has_no_norms():
    assert VectorCritic(5, 2, layer_norm=False).norms is None


def test_layer_norm_is_kept_in_the_model_file_and_the_values_with_it(tmp_path):
    kwargs = {**small_policy_kwargs("MSEPolicy"), "critic_layer_norm": True}
    model = PRMORL(
        "MSEPolicy", dataset=tradeoff_dataset(n_trajectories=300), batch_size=64, seed=0, policy_kwargs=kwargs
    )
    model.learn(50)
    model.save(tmp_path / "model.zip")
    loaded = PRMORL.load(tmp_path / "model.zip")
    assert loaded.policy.critic.norms is not None
    obs, actions = np.zeros((4, 2), np.float32), np.linspace(-1, 1, 4, dtype=np.float32)[:, None]
    prefs = np.full((4, 2), 0.5, np.float32)
    np.testing.assert_array_equal(model.predict_values(obs, actions, prefs), loaded.predict_values(obs, actions, prefs))


def test_a_layer_normalised_critic_learns_the_one_step_returns():
    def error(steps: int) -> float:
        kwargs = {**small_policy_kwargs("MSEPolicy"), "critic_layer_norm": True}
        dataset = tradeoff_dataset(n_trajectories=500)
        model = PRMORL("MSEPolicy", dataset=dataset, batch_size=64, seed=0, policy_kwargs=kwargs)
        model.learn(steps)
        # Where the data's actions are dense: the normalised features bound the values extrapolated beyond.
        actions = np.linspace(-0.6, 0.6, 13, dtype=np.float32)[:, None]
        values = model.predict_values(np.zeros((13, 2), np.float32), actions, np.full((13, 2), 0.5, np.float32))
        return float(np.abs(values - tradeoff_rewards(actions)).mean())

    assert error(1500) < 0.3 * error(0)
