"""The adaptation's settings dataclasses, the three method functions and the flat form that dispatches to them."""

import numpy as np
import pytest

from sb3_prmorl.adaptation import (
    AdaptationRollouts,
    GradientAdaptation,
    OracleAdaptation,
    adapt_bc_weights,
    adapt_gradient,
    adapt_oracle,
    fixed_bc_weights,
)
from sb3_prmorl.toy import TOY_ENV_ID, PeakedModel

PREFS = np.array([[0.0, 1.0], [0.4, 0.6], [0.9, 0.1]])


def test_the_flat_form_is_the_method_function_with_the_same_settings():
    flat = adapt_bc_weights(PeakedModel(), TOY_ENV_ID, PREFS, seed=5, n_iterations=2, n_trajectories=4, max_steps=3)
    direct = adapt_gradient(
        PeakedModel(),
        TOY_ENV_ID,
        PREFS,
        GradientAdaptation(n_iterations=2, n_trajectories=4),
        AdaptationRollouts(max_steps=3),
        seed=5,
    )
    np.testing.assert_array_equal(flat.weights, direct.weights)
    assert flat.metadata["n_iterations"] == 2 and flat.metadata["n_trajectories"] == 4
    assert len(flat.metadata["history"]["mean"]) == 3

    flat = adapt_bc_weights(PeakedModel(), TOY_ENV_ID, PREFS, method="oracle", oracle_grid_size=5, oracle_episodes=1)
    direct = adapt_oracle(PeakedModel(), TOY_ENV_ID, PREFS, OracleAdaptation(grid_size=5, n_episodes=1))
    np.testing.assert_array_equal(flat.weights, direct.weights)
    assert len(flat.metadata["grid"]) == 5

    np.testing.assert_array_equal(
        adapt_bc_weights(PeakedModel(), None, PREFS, method="fixed", fixed_weight=0.7).weights,
        fixed_bc_weights(PeakedModel(), PREFS, 0.7).weights,
    )


def test_an_option_of_another_method_is_refused_by_name():
    with pytest.raises(TypeError, match="n_iterations"):
        adapt_bc_weights(PeakedModel(), TOY_ENV_ID, PREFS, method="oracle", n_iterations=2)
    with pytest.raises(TypeError, match="oracle_grid_size"):
        adapt_bc_weights(PeakedModel(), TOY_ENV_ID, PREFS, oracle_grid_size=4)
    with pytest.raises(TypeError, match="fixed_weight"):
        adapt_bc_weights(PeakedModel(), TOY_ENV_ID, PREFS, method="oracle", fixed_weight=0.3)
    with pytest.raises(TypeError, match="n_trajectory"):
        adapt_bc_weights(PeakedModel(), TOY_ENV_ID, PREFS, n_trajectory=4)


@pytest.mark.parametrize(
    ("make", "message"),
    [
        (lambda: GradientAdaptation(ratio_clip=0.0), "ratio_clip"),
        (lambda: GradientAdaptation(n_trajectories=1), "n_trajectories >= 2"),
        (lambda: GradientAdaptation(n_updates=0), "n_updates >= 1"),
        (lambda: GradientAdaptation(init_std=2.0), "init_std"),
        (lambda: OracleAdaptation(grid_size=0), "oracle_grid_size"),
        (lambda: OracleAdaptation(n_episodes=0), "oracle_episodes"),
    ],
)
def test_settings_refuse_bad_values(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_more_iterations_move_the_weight_closer_to_the_best():
    # The toy's utility peaks at a known w_bc per preference; Algorithm 2 from 0.5 must approach it.
    from sb3_prmorl.toy import peak_bc_weight

    peaks = peak_bc_weight(PREFS)
    errors = [
        np.abs(
            adapt_gradient(
                PeakedModel(), TOY_ENV_ID, PREFS, GradientAdaptation(n_iterations=n, init_mean=0.5), seed=1
            ).weights
            - peaks
        ).mean()
        for n in (1, 8)
    ]
    assert errors[1] < errors[0]
