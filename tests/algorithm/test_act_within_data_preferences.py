"""act_within_data_preferences: beyond the data's behaviour preferences the networks act at the nearest one inside."""

import numpy as np
import pytest

from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs

OUTSIDE = np.array([[1.0, 0.0], [0.95, 0.05], [0.05, 0.95]])


@pytest.fixture(scope="module")
def models(embedded_dataset):
    # float32: bfloat16 would round the clipped and the hand-made nearest preference differently.
    kwargs = {
        "dataset": embedded_dataset,
        "seed": 0,
        "use_bf16": False,
        "policy_kwargs": small_policy_kwargs("MSEPolicy"),
    }
    plain = PRMORL("MSEPolicy", **kwargs).learn(30)
    clipped = PRMORL("MSEPolicy", act_within_data_preferences=True, **kwargs)
    clipped.policy.load_state_dict(plain.policy.state_dict())
    return plain, clipped


def test_the_range_is_that_of_the_trajectories_behaviour_preferences(models, embedded_dataset):
    behaviour = embedded_dataset.estimated_preferences()
    low, high = models[1].data_preference_range
    np.testing.assert_allclose(low, behaviour.min(axis=0), rtol=1e-6)
    np.testing.assert_allclose(high, behaviour.max(axis=0), rtol=1e-6)
    assert 0.1 < low[0] < high[0] < 0.7  # the embedded data's speed weights span about [0.17, 0.62]


def test_outside_the_range_it_acts_as_at_the_nearest_preference_inside(models, embedded_dataset):
    plain, clipped = models
    (low_1, _), (high_1, _) = clipped.data_preference_range  # the speed weight's bounds
    nearest = np.array([[high_1, 1 - high_1], [high_1, 1 - high_1], [low_1, 1 - low_1]])
    observations = embedded_dataset.observations[:3]
    bc_weights = np.full(3, 0.5)
    actions = clipped.predict_batch(observations, OUTSIDE, bc_weights)
    np.testing.assert_allclose(actions, plain.predict_batch(observations, nearest, bc_weights), atol=1e-6)
    assert not np.allclose(plain.predict_batch(observations, OUTSIDE, bc_weights), actions, atol=1e-3)
    # Inside the range nothing changes.
    inside = np.array([[0.4, 0.6]] * 3)
    np.testing.assert_array_equal(
        clipped.predict_batch(observations, inside, bc_weights), plain.predict_batch(observations, inside, bc_weights)
    )


def test_save_and_load_keep_the_range_without_the_data(models, embedded_dataset, tmp_path):
    clipped = models[1]
    clipped.save(tmp_path / "model.zip")
    loaded = PRMORL.load(tmp_path / "model.zip")
    assert loaded.act_within_data_preferences and loaded.data_preference_range == clipped.data_preference_range
    observations = embedded_dataset.observations[:3]
    np.testing.assert_array_equal(
        loaded.predict_batch(observations, OUTSIDE, np.full(3, 0.5)),
        clipped.predict_batch(observations, OUTSIDE, np.full(3, 0.5)),
    )


def test_the_onnx_graph_clips_as_predict_does(models, embedded_dataset, tmp_path):
    onnxruntime = pytest.importorskip("onnxruntime")
    clipped = models[1]
    clipped.export_onnx(tmp_path / "policy.onnx")
    session = onnxruntime.InferenceSession(str(tmp_path / "policy.onnx"), providers=["CPUExecutionProvider"])
    observations = embedded_dataset.observations[:3].astype(np.float32)
    bc_weights = np.full(3, 0.5, dtype=np.float32)
    (actions,) = session.run(
        None, {"observation": observations, "preference": OUTSIDE.astype(np.float32), "bc_weight": bc_weights}
    )
    np.testing.assert_allclose(actions, clipped.predict_batch(observations, OUTSIDE, bc_weights), atol=1e-5)


@pytest.mark.parametrize(
    ("policy", "theta", "expected"),
    [
        ("DiffusionPolicy", 0.0, True),
        ("DiffusionPolicy", 1.0, False),
        ("MSEPolicy", 0.0, False),
        ("CVAEPolicy", 0.0, False),
    ],
)
def test_the_default_is_on_only_for_diffusion_trained_at_the_behaviour_preferences(
    embedded_dataset, policy, theta, expected
):
    model = PRMORL(policy, dataset=embedded_dataset, theta=theta, policy_kwargs=small_policy_kwargs(policy))
    assert model.act_within_data_preferences is expected
    explicit = PRMORL(policy, dataset=embedded_dataset, theta=theta, act_within_data_preferences=not expected,
                      policy_kwargs=small_policy_kwargs(policy))  # fmt: skip
    assert explicit.act_within_data_preferences is (not expected)
