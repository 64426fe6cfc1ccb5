"""The MOSB summary: a registry variant stands for the library's defaults only where it trains with the same
settings, and the "ahead" test is the issue's (a lead beyond both seed stds)."""

from __future__ import annotations

import numpy as np
import pytest
from core import DATASETS, METHODS
from mosb_summary import Entry, is_ahead, ran_current_defaults, resolved_settings

from sb3_prmorl import PRMORL
from tests.algorithm.test_settings_from_data import _dataset, multi_preference_returns, single_preference_returns

WALKER2D = DATASETS["mosb-walker2d-medium"]


def _model(method: str, returns: np.ndarray) -> PRMORL:
    kwargs = WALKER2D.model_kwargs(METHODS[method])
    return PRMORL(METHODS[method].policy, dataset=_dataset(returns), seed=0, **kwargs)


@pytest.mark.parametrize(
    ("variant", "defaults"),
    [("cvae-eta1-clipz", "cvae-defaults"), ("mse", "mse-defaults"), ("flow-returns-eta0.1", "flow-defaults")],
)
def test_a_variant_that_spells_out_the_single_preference_defaults_resolves_to_them(variant, defaults) -> None:
    returns = single_preference_returns()
    assert resolved_settings(METHODS[variant], WALKER2D, returns) == resolved_settings(
        METHODS[defaults], WALKER2D, returns
    )
    # And the models built both ways train with the same settings.
    spelled, chosen = _model(variant, returns), _model(defaults, returns)
    assert (spelled.theta, spelled.bc_scale) == (chosen.theta, chosen.bc_scale)
    assert spelled.policy_kwargs == chosen.policy_kwargs


def test_variants_that_differ_from_the_defaults_do_not_resolve_to_them() -> None:
    single, multi = single_preference_returns(), multi_preference_returns()
    cvae_defaults = resolved_settings(METHODS["cvae-defaults"], WALKER2D, single)
    # Without the latent clip, on the same data.
    assert resolved_settings(METHODS["cvae-eta1"], WALKER2D, single) != cvae_defaults
    # On multi-preference data the defaults take theta 0 and the D4MORL eta.
    assert resolved_settings(METHODS["cvae-eta1-clipz"], WALKER2D, multi) != resolved_settings(
        METHODS["cvae-defaults"], WALKER2D, multi
    )
    # The same eta with the other source of lambda.
    assert resolved_settings(METHODS["flow-defaults-eta0.1"], WALKER2D, single) != resolved_settings(
        METHODS["flow-defaults"], WALKER2D, single
    )


def test_ahead_needs_a_lead_beyond_both_seed_stds() -> None:
    best = Entry("a", "a", 5000, np.array([9.0, 10.0, 11.0]))  # mean 10, std 1
    assert is_ahead(best, Entry("b", "b", 5000, np.array([7.5, 8.0, 8.5]))) == "yes"  # lead 2 > 1 + 0.5
    assert is_ahead(best, Entry("b", "b", 5000, np.array([8.0, 8.5, 9.0]))) == "no"  # lead 1.5 = 1 + 0.5
    assert is_ahead(best, Entry("b", "b", 4000, np.array([9.0]))) == "no"  # lead 1 against a std of 1
    assert is_ahead(best, None) == "-"


def test_defaults_cells_count_only_where_they_ran_this_checkout_s_defaults() -> None:
    single, multi = single_preference_returns(), multi_preference_returns()
    record = _model("flow-defaults", single).settings_from_data
    # A cell that records the settings it ran counts while they are the defaults; one with older ones does not.
    assert ran_current_defaults("flow", [{"settings_from_data": record}], single)
    assert not ran_current_defaults("flow", [{"settings_from_data": {**record, "bc_scale": 1.0}}], single)
    # A cell from before the record: the Flow defaults have changed on single-preference data, not on the others.
    assert not ran_current_defaults("flow", [{}], single)
    assert ran_current_defaults("flow", [{}], multi)
    assert ran_current_defaults("mse", [{}], single)
