"""The sampling chains' step counts: one value, whichever way it is given, and the actor runs it."""

import pytest

from sb3_prmorl import PRMORL
from sb3_prmorl.diffusion import DEFAULT_DIFFUSION_STEPS
from sb3_prmorl.flow import DEFAULT_EULER_STEPS
from sb3_prmorl.toy import tradeoff_dataset

SMALL = {"critic_arch": (32, 32), "actor_kwargs": {"hidden_dim": 32}}
CHAINS = [
    ("FlowPolicy", "n_flow_steps", DEFAULT_EULER_STEPS),
    ("DiffusionPolicy", "n_diffusion_steps", DEFAULT_DIFFUSION_STEPS),
]


@pytest.fixture(scope="module")
def dataset():
    return tradeoff_dataset(n_trajectories=20)


def _model(dataset, policy, actor_kwargs=None, **kwargs):
    policy_kwargs = {**SMALL, "actor_kwargs": {**SMALL["actor_kwargs"], **(actor_kwargs or {})}}
    return PRMORL(policy, dataset=dataset, policy_kwargs=policy_kwargs, seed=0, **kwargs)


@pytest.mark.parametrize(("policy", "name", "default"), CHAINS)
def test_the_default_steps(dataset, policy, name, default):
    model = _model(dataset, policy)
    assert getattr(model, name) == default == model.actor.n_steps


@pytest.mark.parametrize(("policy", "name", "default"), CHAINS)
def test_steps_given_in_actor_kwargs_are_the_models(dataset, policy, name, default):
    # They used to build the actor while the model's attribute kept the default.
    model = _model(dataset, policy, actor_kwargs={"n_steps": default + 3})
    assert getattr(model, name) == default + 3 == model.actor.n_steps


@pytest.mark.parametrize(("policy", "name", "default"), CHAINS)
def test_steps_given_both_ways_must_agree(dataset, policy, name, default):
    assert _model(dataset, policy, actor_kwargs={"n_steps": 7}, **{name: 7}).actor.n_steps == 7
    with pytest.raises(ValueError, match=rf"{name}=4 and policy_kwargs\['actor_kwargs'\]\['n_steps'\]=7 disagree"):
        _model(dataset, policy, actor_kwargs={"n_steps": 7}, **{name: 4})


@pytest.mark.parametrize("steps", [0, 2.5])
def test_steps_must_be_a_positive_integer(dataset, steps):
    with pytest.raises(ValueError, match="n_flow_steps must be a positive integer"):
        _model(dataset, "FlowPolicy", n_flow_steps=steps)


def test_another_policys_chain_is_left_alone(dataset):
    # The Flow policy's n_steps says nothing about the diffusion chain it does not have.
    model = _model(dataset, "FlowPolicy", actor_kwargs={"n_steps": 8})
    assert model.n_diffusion_steps == DEFAULT_DIFFUSION_STEPS and model.n_flow_steps == 8
