"""Each policy's training defaults, and that the paper's settings and explicit arguments override them."""

import pytest

from sb3_prmorl import PAPER_SETTINGS, PRMORL, paper_settings
from sb3_prmorl.toy import tradeoff_dataset


@pytest.mark.parametrize(
    ("policy", "learning_rate", "policy_delay"),
    [("MSEPolicy", 3e-4, 1), ("CVAEPolicy", 3e-4, 2), ("DiffusionPolicy", 1e-3, 1), ("FlowPolicy", 3e-4, 1)],
)
def test_each_policy_has_its_measured_defaults(policy, learning_rate, policy_delay):
    model = PRMORL(policy, dataset=tradeoff_dataset(20), _init_setup_model=False)
    assert (model.learning_rate, model.policy_delay) == (learning_rate, policy_delay)


def test_the_optimisers_start_at_the_default_rate():
    model = PRMORL("DiffusionPolicy", dataset=tradeoff_dataset(20), device="cpu")
    model.learn(2)
    rates = {group["lr"] for opt in (model.actor.optimizer, model.critic.optimizer) for group in opt.param_groups}
    assert rates == {1e-3}


def test_paper_settings_and_explicit_arguments_win():
    dataset = tradeoff_dataset(20)
    paper = PRMORL("DiffusionPolicy", dataset=dataset, **PAPER_SETTINGS, _init_setup_model=False)
    assert (paper.learning_rate, paper.policy_delay) == (3e-4, 2)
    chosen = PRMORL("DiffusionPolicy", dataset=dataset, learning_rate=5e-4, policy_delay=3, _init_setup_model=False)
    assert (chosen.learning_rate, chosen.policy_delay) == (5e-4, 3)


def test_paper_settings_per_regulariser_and_data():
    assert paper_settings("DiffusionPolicy", "d4morl-amateur")["theta"] == 1.0
    assert paper_settings("DiffusionPolicy", "d4morl-expert")["theta"] == 0.0
    assert paper_settings("CVAEPolicy", "d4morl-amateur") == {**PAPER_SETTINGS, "theta": 0.0, "bc_scale": 200.0}
    assert paper_settings("MSEPolicy", "mosb:MOSB-Hopper-v5") == {**PAPER_SETTINGS, "theta": 1.0, "bc_scale": 0.5}
    with pytest.raises(ValueError, match="'D4RL'"):
        paper_settings("MSEPolicy", "D4RL")
    with pytest.raises(ValueError, match="'TD3Policy'"):
        paper_settings("TD3Policy", "d4morl-expert")
