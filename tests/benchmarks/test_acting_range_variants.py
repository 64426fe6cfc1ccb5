"""acting_range.py evaluates a stored model in each variant on the same episodes, at the w_bc each one names."""

from __future__ import annotations

import argparse
from pathlib import Path

import acting_range
import core
import numpy as np
import pytest
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs

NAME = "halfcheetah-amateur_mse_s0"


def _args(
    tmp_path: Path,
    bc_weights: list[float] | None,
    adaptations: list[str] | None = None,
    choose: bool = False,
    flow_sampler: bool = False,
) -> argparse.Namespace:
    return argparse.Namespace(
        models=tmp_path / "models",
        bc_weights=bc_weights,
        adaptations=adaptations,
        choose_acting_range=choose,
        flow_sampler=flow_sampler,
        preferences=3,
        episodes=1,
        diffusion_candidates=4,
    )


def _stored_model(embedded_dataset, tmp_path: Path, within_data: bool = False) -> Path:
    model = PRMORL("MSEPolicy", dataset=embedded_dataset, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    model.learn(20)
    model.act_within_data_preferences = within_data
    path = tmp_path / "models" / f"{NAME}.zip"
    path.parent.mkdir()
    model.save(path)
    return path


def test_fixed_bc_weights_beside_the_model_as_trained(embedded_dataset, tmp_path: Path) -> None:
    _stored_model(embedded_dataset, tmp_path)
    store = core.CellStore(tmp_path / "cells")
    acting_range.run_cell("halfcheetah-amateur", embedded_dataset, "mse", 0, _args(tmp_path, [0.5, 1.0]), store)
    cell = store.load(NAME)
    assert cell["variants"] == ["as_trained", "w_bc_0.5", "w_bc_1"]
    # Not adapted, the model acts at its default w_bc 0.5: the same weights and, on the same episodes, the same front.
    assert cell["as_trained"]["bc_weights"] == cell["w_bc_0.5"]["bc_weights"] == [0.5] * 3
    assert cell["as_trained"]["mean_returns"] == cell["w_bc_0.5"]["mean_returns"]
    assert cell["w_bc_1"]["bc_weights"] == [1.0] * 3
    assert cell["w_bc_1"]["mean_returns"] != cell["w_bc_0.5"]["mean_returns"]

    acting_range.report(argparse.Namespace(out=tmp_path))
    table = (tmp_path / "report.md").read_text()
    assert "| Hv, as trained | Hv, w bc 0.5 | Hv, w bc 1 | EU, as trained |" in table


def test_adapting_anew_with_other_settings(embedded_dataset, tmp_path: Path) -> None:
    path = _stored_model(embedded_dataset, tmp_path)
    store = core.CellStore(tmp_path / "cells")
    options = '{"n_iterations": 1, "n_trajectories": 2, "ratio_clip": null}'
    acting_range.run_cell(
        "halfcheetah-amateur", embedded_dataset, "mse", 0, _args(tmp_path, None, [f"quick={options}"]), store
    )
    cell = store.load(NAME)
    assert cell["variants"] == ["as_trained", "adapt_quick"]
    assert cell["adaptations"] == {"adapt_quick": {"n_iterations": 1, "n_trajectories": 2, "ratio_clip": None}}
    assert cell["as_trained"]["bc_weights"] == [0.5] * 3
    # The same adaptation by hand, seeded as the cells are, gives the weights the variant acted with.
    model = PRMORL.load(path, dataset=embedded_dataset)
    preferences = acting_range.grid_subset(2, 3)
    weights = model.adapt_weight("MO-HalfCheetah-v2", preferences, n_iterations=1, n_trajectories=2,
                                 ratio_clip=None, seed=1, replace=True)  # fmt: skip
    assert cell["adapt_quick"]["bc_weights"] == np.round(weights, 4).tolist() != [0.5] * 3


def test_the_chosen_acting_range_beside_both_modes(embedded_dataset, tmp_path: Path) -> None:
    path = _stored_model(embedded_dataset, tmp_path)
    store = core.CellStore(tmp_path / "cells")
    acting_range.run_cell("halfcheetah-amateur", embedded_dataset, "mse", 0, _args(tmp_path, None, choose=True), store)
    cell = store.load(NAME)
    assert cell["variants"] == ["given_preference", "within_data", "chosen"]
    choice = cell["chosen"]["acting_range_choice"]
    # The same choice by hand, seeded as the cells are; the chosen front is that mode's, on the same episodes.
    model = PRMORL.load(path, dataset=embedded_dataset)
    by_hand = model.choose_acting_range("MO-HalfCheetah-v2", acting_range.grid_subset(2, 3), seed=2).as_dict()
    assert {key: choice[key] for key in by_hand} == by_hand and choice["n_beyond"] > 0
    chosen_mode = "within_data" if choice["within_data"] else "given_preference"
    assert cell["chosen"]["mean_returns"] == cell[chosen_mode]["mean_returns"]


def test_the_choice_after_a_re_adaptation_acts_with_the_stored_weights(embedded_dataset, tmp_path: Path) -> None:
    _stored_model(embedded_dataset, tmp_path)
    store = core.CellStore(tmp_path / "cells")
    options = '{"n_iterations": 1, "n_trajectories": 2}'
    args = _args(tmp_path, None, [f"quick={options}"], choose=True)
    acting_range.run_cell("halfcheetah-amateur", embedded_dataset, "mse", 0, args, store)
    cell = store.load(NAME)
    assert cell["variants"] == ["as_trained", "adapt_quick", "chosen"]
    assert cell["adapt_quick"]["bc_weights"] != [0.5] * 3
    assert cell["chosen"]["bc_weights"] == cell["as_trained"]["bc_weights"] == [0.5] * 3


def test_a_cell_of_other_variants_is_kept_and_named(embedded_dataset, tmp_path: Path, capsys) -> None:
    store = core.CellStore(tmp_path / "cells")
    stored = {"cell": NAME, "data_fingerprint": embedded_dataset.fingerprint()}  # the two acting ranges
    store.save(NAME, stored)
    acting_range.run_cell("halfcheetah-amateur", embedded_dataset, "mse", 0, _args(tmp_path, [1.0]), store)
    assert "made with other variants ['as_trained', 'within_data']" in capsys.readouterr().out
    assert store.load(NAME) == stored


def test_as_trained_keeps_the_models_own_acting_range(embedded_dataset, tmp_path: Path) -> None:
    # Saved acting within the data's preferences, as a Diffusion model trained at theta 0 is.
    _stored_model(embedded_dataset, tmp_path, within_data=True)
    fixed, ranges = core.CellStore(tmp_path / "fixed"), core.CellStore(tmp_path / "ranges")
    acting_range.run_cell("halfcheetah-amateur", embedded_dataset, "mse", 0, _args(tmp_path, [1.0]), fixed)
    acting_range.run_cell("halfcheetah-amateur", embedded_dataset, "mse", 0, _args(tmp_path, None), ranges)
    as_trained, fixed_weight = fixed.load(NAME)["as_trained"], fixed.load(NAME)["w_bc_1"]
    given, within = ranges.load(NAME)["given_preference"], ranges.load(NAME)["within_data"]
    assert as_trained["act_within_data_preferences"] and fixed_weight["act_within_data_preferences"]
    assert within["act_within_data_preferences"] and not given["act_within_data_preferences"]
    # The grid's ends lie beyond the data's preferences, so the two ranges act apart there; as trained is within.
    assert as_trained["mean_returns"] == within["mean_returns"] != given["mean_returns"]


def test_a_flow_model_acts_with_its_behaviour_flow_within_the_block(embedded_dataset) -> None:
    model = PRMORL("FlowPolicy", dataset=embedded_dataset, seed=0, policy_kwargs=small_policy_kwargs("FlowPolicy"))
    model.learn(20)
    observations = embedded_dataset.observations[:4]
    preferences = np.full((4, 2), 0.5)
    one_step = model.predict_batch(observations, preferences)
    with acting_range.acting_with_behaviour_flow(model):
        flow = model.predict_batch(observations, preferences)
    conditions = model._conditions(
        model.policy.normalize_observation(th.as_tensor(observations, dtype=th.float32)),
        th.as_tensor(preferences, dtype=th.float32),
        th.full((4, 1), model.default_bc_weight),
    )
    with th.no_grad():
        expected = model.policy.actor.flow.sample(conditions, th.zeros(4, model.policy.actor.action_dim))
    np.testing.assert_allclose(flow, model.policy.unscale_action(expected.numpy()), atol=1e-6)
    assert not np.allclose(flow, one_step)
    # Outside the block the one-step policy acts again.
    np.testing.assert_array_equal(model.predict_batch(observations, preferences), one_step)


def test_the_flow_sampler_needs_a_flow_model(embedded_dataset, tmp_path: Path) -> None:
    model = PRMORL("MSEPolicy", dataset=embedded_dataset, seed=0, policy_kwargs=small_policy_kwargs("MSEPolicy"))
    with pytest.raises(ValueError, match="needs a Flow model, got a MSEPolicy"):
        with acting_range.acting_with_behaviour_flow(model):
            pass
