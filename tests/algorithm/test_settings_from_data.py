"""Settings left to the data: single- and multi-preference data get theirs, logged, saved, and explicit ones win."""

from __future__ import annotations

import logging

import numpy as np
import pytest

from sb3_prmorl import PRMORL
from sb3_prmorl.data import MODataset
from sb3_prmorl.policies import CVAEPolicy, FlowPolicy, MSEPolicy
from sb3_prmorl.settings_from_data import (
    SINGLE_PREFERENCE_SPREAD,
    behaviour_preference_spread,
    choose_settings,
    data_kind,
)
from sb3_prmorl.toy import ToyMOEnv

N_TRAJECTORIES, LENGTH = 12, 4


def _dataset(returns: np.ndarray) -> MODataset:
    """Trajectories of LENGTH steps whose vector returns are the given rows (rewards spread evenly)."""
    rng = np.random.default_rng(0)
    n = len(returns) * LENGTH
    terminals = np.zeros(n, dtype=bool)
    terminals[LENGTH - 1 :: LENGTH] = True
    return MODataset(
        observations=rng.normal(size=(n, 2)),
        actions=rng.uniform(-1, 1, size=(n, 2)),
        rewards=np.repeat(np.asarray(returns, dtype=np.float64) / LENGTH, LENGTH, axis=0),
        next_observations=rng.normal(size=(n, 2)),
        terminals=terminals,
        timeouts=np.zeros(n, dtype=bool),
        trajectory_lengths=np.full(len(returns), LENGTH),
        env_id="MO-Toy-v0",
    )


def single_preference_returns() -> np.ndarray:
    """One behaviour policy: the returns grow together along one direction (w ~ (0.8, 0.2)); two short falls."""
    scale = np.linspace(50.0, 100.0, N_TRAJECTORIES)
    returns = np.stack([0.8 * scale, 0.2 * scale], axis=1)
    returns[:2] = [[5.0, 9.0], [2.0, 12.0]]  # fallen early: other directions, but far below the best sums
    return returns


def multi_preference_returns() -> np.ndarray:
    """Many behaviour policies along a front: the same return sum at trade-offs from (0.1, 0.9) to (0.9, 0.1)."""
    w1 = np.linspace(0.1, 0.9, N_TRAJECTORIES)
    return 100.0 * np.stack([w1, 1.0 - w1], axis=1)


def test_spread_matches_a_hand_computation() -> None:
    # Sums 10, 10, 10, 2: the last is below 0.75 of the best and is left out; w_1 of the rest is 0.2, 0.5, 0.8.
    returns = np.array([[2.0, 8.0], [5.0, 5.0], [8.0, 2.0], [0.0, 2.0]])
    low, high = np.percentile([0.2, 0.5, 0.8], [5.0, 95.0])
    assert behaviour_preference_spread(returns) == pytest.approx(high - low)
    # With every trajectory counted, the fallen one (w_1 = 0) widens it.
    low, high = np.percentile([0.2, 0.5, 0.8, 0.0], [5.0, 95.0])
    assert behaviour_preference_spread(returns, top_fraction=0.0) == pytest.approx(high - low)


def test_kinds_of_the_toy_datasets() -> None:
    kind, spread = data_kind(single_preference_returns())
    assert kind == "single-preference" and spread < SINGLE_PREFERENCE_SPREAD
    kind, spread = data_kind(multi_preference_returns())
    assert kind == "multi-preference" and spread > SINGLE_PREFERENCE_SPREAD


def test_each_kind_gets_its_settings() -> None:
    single = PRMORL("MSEPolicy", dataset=_dataset(single_preference_returns()), seed=0)
    assert (single.theta, single.bc_scale) == (1.0, MSEPolicy.single_preference_bc_scale)
    assert single.replay_buffer.theta == 1.0
    assert single.settings_from_data["kind"] == "single-preference"
    assert single.settings_from_data["chosen"] == ["theta", "bc_scale", "lambda_from"]
    assert single.lambda_from == MSEPolicy.single_preference_lambda_from
    multi = PRMORL("MSEPolicy", dataset=_dataset(multi_preference_returns()), seed=0)
    assert (multi.theta, multi.bc_scale) == (0.0, MSEPolicy.default_bc_scale)
    assert multi.replay_buffer.theta == 0.0
    assert multi.settings_from_data["kind"] == "multi-preference"


def test_the_cvae_actor_gets_its_latent_clip_on_single_preference_data_only() -> None:
    single = PRMORL("CVAEPolicy", dataset=_dataset(single_preference_returns()), seed=0)
    assert single.bc_scale == CVAEPolicy.single_preference_bc_scale
    assert single.policy.actor.clip_posterior_latents and single.policy.actor_target.clip_posterior_latents
    multi = PRMORL("CVAEPolicy", dataset=_dataset(multi_preference_returns()), seed=0)
    assert not multi.policy.actor.clip_posterior_latents
    # A model built before it saw data (from an env's spaces) follows the choice when it is given some.
    later = PRMORL("CVAEPolicy", env=ToyMOEnv(), seed=0)
    assert later.settings_from_data is None and not later.policy.actor.clip_posterior_latents
    later.set_dataset(_dataset(single_preference_returns()))
    assert later.settings_from_data["kind"] == "single-preference" and later.replay_buffer.theta == 1.0
    assert later.policy.actor.clip_posterior_latents and later.policy.actor_target.clip_posterior_latents


def test_the_flow_policy_takes_lambda_from_the_returns_on_single_preference_data_only() -> None:
    single = PRMORL("FlowPolicy", dataset=_dataset(single_preference_returns()), seed=0)
    assert (single.theta, single.bc_scale, single.lambda_from) == (1.0, 0.1, "returns")
    # The actor's Q term is normalised by the batch's returns, not by the critic's values.
    batch = single.replay_buffer.sample(16)
    _, _, scale = single._actor_loss(batch, single._conditions(batch.observations, batch.preferences, batch.bc_weights))
    expected = 1.0 / (batch.returns_to_go * batch.preferences).sum(dim=1).abs().mean()
    assert scale.item() == pytest.approx(expected.item(), rel=1e-6)
    multi = PRMORL("FlowPolicy", dataset=_dataset(multi_preference_returns()), seed=0)
    assert (multi.theta, multi.bc_scale, multi.lambda_from) == (0.0, FlowPolicy.default_bc_scale, "critic")
    assert multi.replay_buffer.returns_to_go is None
    # An explicit eta keeps the paper's lambda.
    assert PRMORL("FlowPolicy", dataset=_dataset(single_preference_returns()), bc_scale=1.0).lambda_from == "critic"


def test_explicit_arguments_win() -> None:
    data = _dataset(single_preference_returns())
    model = PRMORL("CVAEPolicy", dataset=data, theta=0.0, bc_scale=7.0, seed=0)
    assert (model.theta, model.bc_scale, model.replay_buffer.theta) == (0.0, 7.0, 0.0)
    # lambda's source, left to the data with an explicit eta, stays the paper's.
    assert model.settings_from_data["chosen"] == ["lambda_from"] and model.lambda_from == "critic"
    # An explicit eta keeps the actor as given: no latent clip.
    assert not model.policy.actor.clip_posterior_latents
    half = PRMORL("MSEPolicy", dataset=data, bc_scale=3.0, seed=0)
    assert (half.theta, half.bc_scale) == (1.0, 3.0)
    assert half.settings_from_data["chosen"] == ["theta", "lambda_from"]
    kept = choose_settings(
        single_preference_returns(),
        multi_preference_bc_scale=50.0,
        single_preference_bc_scale=1.0,
        single_preference_actor_kwargs={"clip_posterior_latents": True},
        actor_kwargs={"clip_posterior_latents": False},
    )
    assert kept.actor_kwargs == {} and "clip_posterior_latents" not in kept.chosen


def test_lambda_s_source_is_chosen_with_eta_and_an_explicit_one_wins() -> None:
    def choice(**given):
        return choose_settings(
            single_preference_returns() if given.pop("single", True) else multi_preference_returns(),
            multi_preference_bc_scale=50.0,
            single_preference_bc_scale=0.1,
            single_preference_lambda_from="returns",
            **given,
        )

    assert choice().lambda_from == "returns" and "lambda_from" in choice().chosen
    assert choice(single=False).lambda_from == "critic"
    # eta's scale depends on lambda: an explicit eta keeps the paper's lambda, unless lambda is given too.
    assert choice(bc_scale=2.0).lambda_from == "critic"
    assert choice(bc_scale=2.0, lambda_from="returns").lambda_from == "returns"
    assert (
        choice(lambda_from="critic").lambda_from == "critic"
        and "lambda_from" not in choice(lambda_from="critic").chosen
    )


def test_the_choice_is_logged_in_one_line(caplog: pytest.LogCaptureFixture) -> None:
    with caplog.at_level(logging.INFO, logger="sb3_prmorl.prmorl"):
        PRMORL("MSEPolicy", dataset=_dataset(single_preference_returns()), seed=0)
    lines = [record.getMessage() for record in caplog.records if record.name == "sb3_prmorl.prmorl"]
    assert len(lines) == 1 and "\n" not in lines[0]
    assert "single-preference" in lines[0] and "theta=1.0" in lines[0] and "bc_scale=0.5" in lines[0]


def test_the_choice_is_saved_and_kept_for_other_data(tmp_path) -> None:
    model = PRMORL("MSEPolicy", dataset=_dataset(single_preference_returns()), seed=0)
    model.save(tmp_path / "model.zip")
    # Given multi-preference data after loading, the model keeps the settings it was trained with.
    loaded = PRMORL.load(tmp_path / "model.zip", dataset=_dataset(multi_preference_returns()))
    assert loaded.settings_from_data == model.settings_from_data
    assert (loaded.theta, loaded.bc_scale, loaded.replay_buffer.theta) == (1.0, model.bc_scale, 1.0)
