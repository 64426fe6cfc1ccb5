"""The ONNX graph of export_onnx acts as model.predict does: exactly for MSE, CVAE and Flow, given the noise for
Diffusion."""

import dataclasses
import sys

import numpy as np
import onnxruntime
import pytest
import torch as th

from sb3_prmorl import PRMORL
from sb3_prmorl.cli import main
from sb3_prmorl.policies import MSEActor, PRMORLPolicy
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset

N_ROWS = 1000


def trained_model(policy: str, preference_input: str, actor_kwargs: dict | None = None) -> PRMORL:
    """
    A briefly trained small model, in the default precision (bfloat16 where the CPU runs it fast), whose action
    bounds are not [-1, 1], so that the graph's rescaling counts.
    """
    dataset = tradeoff_dataset(300)
    dataset = dataclasses.replace(dataset, actions=1.5 * dataset.actions + 1.0, action_low=-0.5, action_high=2.5)
    policy_kwargs = small_policy_kwargs(policy)
    if actor_kwargs:
        policy_kwargs = {**policy_kwargs, "actor_kwargs": {**policy_kwargs.get("actor_kwargs", {}), **actor_kwargs}}
    model = PRMORL(
        policy,
        dataset=dataset,
        batch_size=64,
        seed=0,
        preference_input=preference_input,
        n_action_candidates=10,
        policy_kwargs=policy_kwargs,
    )
    return model.learn(300)


def random_inputs(model: PRMORL, rng: np.random.Generator) -> dict[str, np.ndarray]:
    """Observations around the data's, positive preference rows that do not sum to 1, w_bc in [0, 1]."""
    mean, std = model.policy.obs_mean.numpy(), model.policy.obs_std.numpy()
    inputs = {
        "observation": mean + 2.0 * std * rng.normal(size=(N_ROWS, len(mean))),
        "preference": rng.dirichlet(np.ones(2), size=N_ROWS) * rng.uniform(0.5, 2.0, size=(N_ROWS, 1)),
        "bc_weight": rng.uniform(0.0, 1.0, size=N_ROWS),
    }
    return {name: value.astype(np.float32) for name, value in inputs.items()}


def run_onnx(path, inputs: dict[str, np.ndarray]) -> np.ndarray:
    session = onnxruntime.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == list(inputs)
    return session.run(["action"], inputs)[0]


@pytest.mark.parametrize(
    ("policy", "preference_input", "actor_kwargs"),
    [
        ("MSEPolicy", "separate", None),
        ("MSEPolicy", "augmented", None),
        ("CVAEPolicy", "separate", None),
        ("FlowPolicy", "separate", None),
        ("FlowPolicy", "augmented", {"residual": True}),
    ],
)
def test_onnx_reproduces_predict(policy, preference_input, actor_kwargs, tmp_path):
    model = trained_model(policy, preference_input, actor_kwargs)
    model.use_bf16 = True  # the graph is float32 all the same
    path = model.export_onnx(tmp_path / "policy.onnx")
    inputs = random_inputs(model, np.random.default_rng(1))
    model.use_bf16 = False
    expected, _ = model.predict(inputs["observation"], inputs["preference"], bc_weight=inputs["bc_weight"])
    actual = run_onnx(path, inputs)
    assert actual.dtype == np.float32 and actual.shape == expected.shape == (N_ROWS, 1)
    np.testing.assert_allclose(actual, expected, rtol=0, atol=1e-5)
    # One state: the batch dimension is not fixed at export.
    one = {name: value[:1] for name, value in inputs.items()}
    np.testing.assert_allclose(run_onnx(path, one), expected[:1], rtol=0, atol=1e-5)


def test_onnx_diffusion_reproduces_predict_given_noise(tmp_path, monkeypatch):
    model = trained_model("DiffusionPolicy", "augmented")
    model.use_bf16 = True
    path = model.export_onnx(tmp_path / "policy.onnx")
    rng = np.random.default_rng(2)
    inputs = random_inputs(model, rng)
    policy = model.policy
    inputs["noise"] = rng.normal(size=(N_ROWS, 10, 5, 1)).astype(np.float32)
    model.use_bf16 = False
    # predict as it is, but for the chains' noise (N_ROWS states go through act() in several chunks).
    act = policy.act
    noise = th.as_tensor(inputs["noise"])
    monkeypatch.setattr(policy, "act", lambda c, p, deterministic=True: act(c, p, deterministic, noise=noise))
    expected, _ = model.predict(inputs["observation"], inputs["preference"], bc_weight=inputs["bc_weight"])
    np.testing.assert_allclose(run_onnx(path, inputs), expected, rtol=0, atol=1e-5)


def test_refusals_name_the_problem(monkeypatch, tmp_path):
    class OtherPolicy(PRMORLPolicy):
        actor_class = MSEActor
        default_bc_scale = 1.0

    model = PRMORL(OtherPolicy, dataset=tradeoff_dataset(50), policy_kwargs=small_policy_kwargs("MSEPolicy"))
    with pytest.raises(ValueError, match="cannot export a OtherPolicy to ONNX"):
        model.export_onnx(tmp_path / "other.onnx")
    monkeypatch.setitem(sys.modules, "onnxscript", None)  # import onnxscript fails
    model = PRMORL("MSEPolicy", dataset=tradeoff_dataset(50), policy_kwargs=small_policy_kwargs("MSEPolicy"))
    with pytest.raises(ImportError, match=r"needs onnxscript: pip install sb3-prmorl\[onnx\]"):
        model.export_onnx(tmp_path / "mse.onnx")
    assert not (tmp_path / "mse.onnx").exists()


def test_cli_export(small_model_path, tmp_path, capsys):
    assert main(["export", str(small_model_path), "--output", str(tmp_path / "out" / "policy.onnx")]) == 0
    assert (
        "inputs observation (batch, 2), preference (batch, 2), bc_weight (batch), output action"
        in capsys.readouterr().out
    )
    session = onnxruntime.InferenceSession(str(tmp_path / "out" / "policy.onnx"), providers=["CPUExecutionProvider"])
    assert [i.name for i in session.get_inputs()] == ["observation", "preference", "bc_weight"]
    assert main(["export", str(tmp_path / "missing.zip")]) == 2
    error = capsys.readouterr().err
    assert error == f"sb3-prmorl export: error: {tmp_path / 'missing.zip'}: no such model file\n"
