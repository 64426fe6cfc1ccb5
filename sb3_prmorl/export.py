"""ONNX export of a trained PRMORL policy: what ``model.predict(..., deterministic=True)`` computes, as one graph.

The graph takes raw observations and does the rest inside: state normalisation, the preference features of the
model's ``preference_input``, the actor (and for the Diffusion policy the reverse chains and the critic's choice
among the candidates) and the rescaling to the env's action bounds. It runs in float32 whatever ``use_bf16`` says,
and agrees with ``predict`` (``use_bf16=False``) to float rounding: the MSE, CVAE and Flow (z = 0) policies for any
input, the Diffusion policy given the same noise (tested within 1e-5).

Inputs, all float32 with a dynamic batch dimension:

- ``observation``, shape ``(batch, obs_dim)``: raw, unnormalised observations;
- ``preference``, shape ``(batch, n_objectives)``: non-negative rows, normalised to sum to 1 inside (as
  ``predict`` does; the graph does not check them, and an all-zero row gives NaN);
- ``bc_weight``, shape ``(batch,)``: the behaviour-cloning weight ``w_bc`` of each row (an adapted model's
  weights for given preferences: ``model.bc_weights_for(preferences)``);
- ``noise`` (Diffusion policy only), shape ``(batch, n_action_candidates, n_diffusion_steps, act_dim)``: standard
  normal draws of each candidate's reverse chain, in the order the chain uses them (``[..., 0, :]`` is the
  starting ``x_T``, ``[..., i, :]`` the noise added after the ``i``-th denoising step; see
  :meth:`sb3_prmorl.diffusion.GaussianDiffusion.sample`). Given the same noise,
  ``model.policy.act(..., noise=noise)`` picks the same action.

Output: ``action``, shape ``(batch, act_dim)``. The graph's ``metadata_props`` record the policy class and these
sizes.
"""

from __future__ import annotations

import contextlib
import importlib
import logging
import os
import warnings
from collections.abc import Iterator
from pathlib import Path
from typing import Protocol

import torch as th
from torch import nn

from sb3_prmorl._io import atomic_path
from sb3_prmorl.policies import CVAEPolicy, DiffusionPolicy, FlowPolicy, MSEPolicy, PRMORLPolicy
from sb3_prmorl.preferences import clip_preferences, preference_features
from sb3_prmorl.version import __version__

#: The packages that ``torch.onnx.export`` needs beside torch (the ``onnx`` extra).
ONNX_PACKAGES = ("onnx", "onnxscript")
#: The policies whose acting the graph reproduces (MSE, CVAE and Flow with z = 0 exactly, Diffusion given its noise).
EXPORTABLE_POLICIES = (MSEPolicy, CVAEPolicy, DiffusionPolicy, FlowPolicy)


class ExportableModel(Protocol):
    """
    What export needs from a model (a :class:`~sb3_prmorl.prmorl.PRMORL`): its policy and the settings that decide
    how it acts. A protocol, so that this module stands below ``prmorl`` and imports nothing of it.
    """

    policy: PRMORLPolicy
    n_objectives: int | None
    default_bc_weight: float
    preference_input: str
    act_within_data_preferences: bool
    data_preference_range: list[list[float]] | None


class ActingGraph(nn.Module):
    """
    ``predict(observation, preference, bc_weight, deterministic=True)`` as one module, for export.

    :param policy: the trained policy
    :param preference_input: the model's ``preference_input`` (``"separate"`` or ``"augmented"``)
    :param preference_range: the data's behaviour-preference range to clip to (``PRMORL.acting_preferences``), or
        ``None``
    """

    def __init__(
        self, policy: PRMORLPolicy, preference_input: str, preference_range: list[list[float]] | None = None
    ) -> None:
        super().__init__()
        self.policy = policy
        self.preference_input = preference_input
        self.clips_preferences = preference_range is not None
        if preference_range is not None:
            low, high = (th.as_tensor(bound, dtype=th.float32, device=policy.device) for bound in preference_range)
            self.register_buffer("preference_low", low)
            self.register_buffer("preference_high", high)
        low, high = policy.action_space.low, policy.action_space.high
        # float32 as in SB3's unscale_action on float32 bounds (high - low rounded once, before the product).
        self.register_buffer("action_low", th.as_tensor(low, dtype=th.float32, device=policy.device))
        self.register_buffer("action_range", th.as_tensor(high - low, dtype=th.float32, device=policy.device))

    def forward(
        self, observation: th.Tensor, preference: th.Tensor, bc_weight: th.Tensor, noise: th.Tensor | None = None
    ) -> th.Tensor:
        """
        :param observation: raw observations, shape ``(batch, obs_dim)``
        :param preference: non-negative rows, shape ``(batch, n_objectives)``
        :param bc_weight: shape ``(batch,)``
        :param noise: the Diffusion policy's chain noise, shape ``(batch, n_candidates, n_steps, act_dim)``
        :return: actions in the env's bounds, shape ``(batch, act_dim)``
        """
        preference = preference / preference.sum(dim=1, keepdim=True)
        if self.clips_preferences:  # PRMORL.acting_preferences
            preference = clip_preferences(preference, self.preference_low, self.preference_high)
        features = preference_features(preference, bc_weight, self.preference_input)
        conditions = th.cat((self.policy.normalize_observation(observation), features), dim=1)
        if isinstance(self.policy, DiffusionPolicy):
            # One call for the whole batch: the chunking of act() would fix the batch size in the graph.
            actions = self.policy.act_in_one_call(conditions, preference, deterministic=True, noise=noise)
        else:
            actions = self.policy.act(conditions, preference, deterministic=True)
        # SB3's unscale_action: low + 0.5 * (a + 1) * (high - low), in the same order.
        return self.action_low + 0.5 * (actions + 1.0) * self.action_range


@contextlib.contextmanager
def _quiet_exporter() -> Iterator[None]:
    """
    Hide what torch's exporter says about itself rather than this graph: a logged warning per torchvision operator
    it cannot register, one warning per input that shares the batch dimension, and its own deprecations.
    """
    registration = logging.getLogger("torch.onnx._internal.exporter._registration")
    level = registration.level
    registration.setLevel(logging.ERROR)
    try:
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="# The axis name: batch will not be used")
            warnings.filterwarnings("ignore", message=r"`isinstance\(treespec, LeafSpec\)` is deprecated")
            yield
    finally:
        registration.setLevel(level)


def example_inputs(model: ExportableModel, batch: int = 2) -> dict[str, th.Tensor]:
    """
    Inputs of the exported graph, by name, for ``batch`` rows (zero observations, uniform preferences).

    :param model: the model
    :param batch: number of rows
    """
    policy = model.policy
    assert model.n_objectives is not None
    inputs = {
        "observation": th.zeros(batch, policy.obs_dim),
        "preference": th.full((batch, model.n_objectives), 1.0 / model.n_objectives),
        "bc_weight": th.full((batch,), float(model.default_bc_weight)),
    }
    if isinstance(policy, DiffusionPolicy):
        inputs["noise"] = th.zeros(batch, policy.n_action_candidates, policy.actor.n_steps, policy.action_dim)
    return {name: tensor.to(policy.device) for name, tensor in inputs.items()}


def describe_inputs(model: ExportableModel) -> str:
    """
    The graph's inputs and their shapes in one line, such as ``observation (batch, 17), preference (batch, 2), ...``.

    :param model: the model
    """
    shapes = {name: ["batch", *map(str, tensor.shape[1:])] for name, tensor in example_inputs(model).items()}
    return ", ".join(f"{name} ({', '.join(shape)})" for name, shape in shapes.items())


def export_onnx(model: ExportableModel, path: str | os.PathLike[str]) -> Path:
    """
    Write the model's deterministic acting as an ONNX graph (see the module's docstring for its inputs).

    :param model: a PRMORL model with an MSE, CVAE, Diffusion or Flow policy
    :param path: the ``.onnx`` file to write (atomically; its folder is created)
    :return: the path written
    :raises ValueError: for a policy class whose acting the graph cannot reproduce
    :raises ImportError: when the ``onnx`` extra is not installed
    """
    policy = model.policy
    if not isinstance(policy, EXPORTABLE_POLICIES):
        names = ", ".join(cls.__name__ for cls in EXPORTABLE_POLICIES)
        raise ValueError(f"cannot export a {type(policy).__name__} to ONNX: export knows the acting of {names} only")
    for name in ONNX_PACKAGES:
        try:
            importlib.import_module(name)
        except ImportError as error:
            raise ImportError(f"ONNX export needs {name}: pip install sb3-prmorl[onnx]") from error
    inputs = example_inputs(model)
    batch = th.export.Dim("batch")
    preference_range = model.data_preference_range if model.act_within_data_preferences else None
    graph = ActingGraph(policy, model.preference_input, preference_range).train(False)
    # float32 even where the model acts under bfloat16 autocast; no_grad takes the inference path of mish.
    with th.no_grad(), th.autocast(policy.device.type, enabled=False), _quiet_exporter():
        program = th.onnx.export(
            graph,
            tuple(inputs.values()),
            input_names=list(inputs),
            output_names=["action"],
            dynamic_shapes=tuple({0: batch} for _ in inputs),
            dynamo=True,
            verbose=False,
        )
    assert program is not None
    program.model.metadata_props.update(
        {
            "sb3_prmorl_version": __version__,
            "policy": type(policy).__name__,
            "preference_input": model.preference_input,
            "inputs": describe_inputs(model),
        }
    )
    target = Path(path)
    with atomic_path(target) as tmp:
        program.save(tmp, external_data=False)
    return target
