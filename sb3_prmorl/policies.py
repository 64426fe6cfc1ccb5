"""Preference-conditioned policies of PRMORL: a vector critic ensemble and four regularised actors.

Every PRMORL network sees the z-scored state and the augmented preference ``w_hat = ((1 - w_bc) * w, w_bc)``.
Actions live in ``[-1, 1]`` inside the policy; the algorithm rescales them to the environment's bounds.
:class:`OfflineMOPolicy` is the part that knows nothing of ``w_bc`` (state statistics, constructor, safe loading,
acting), shared with the baselines' policies (:mod:`sb3_prmorl.baselines.policies`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule
from torch import nn
from torch.nn import functional as F

from sb3_prmorl.activations import mish
from sb3_prmorl.diffusion import GaussianDiffusion
from sb3_prmorl.flow import DEFAULT_EULER_STEPS, FlowMatching
from sb3_prmorl.safe_pickle import load_policy

#: Added to the dataset's state standard deviation before dividing (SPEC).
OBS_STD_EPS = 1e-3


def mlp(input_dim: int, output_dim: int, net_arch: Sequence[int], activation: type[nn.Module]) -> nn.Sequential:
    """A plain MLP: ``Linear`` layers of the given widths with ``activation`` between them."""
    layers: list[nn.Module] = []
    for width in net_arch:
        layers += [nn.Linear(input_dim, width), activation()]
        input_dim = width
    layers.append(nn.Linear(input_dim, output_dim))
    return nn.Sequential(*layers)


def _placeholder_schedule(progress_remaining: float) -> float:
    """The schedule a policy rebuilt by ``policy.load`` builds its optimisers with (their state is not in the file).

    A module-level function, unlike a lambda, can be pickled into the saved policy.
    """
    return 0.0


def _member_parameters(weight: th.Tensor, bias: th.Tensor, members: slice, detach: bool) -> tuple[th.Tensor, th.Tensor]:
    """An ensemble layer's weight and bias for the members asked for, detached from the graph if asked."""
    # Indexing with the full slice would add a slice-backward (a zero-fill and copy) per layer.
    if members != slice(None):
        weight, bias = weight[members], bias[members]
    return (weight.detach(), bias.detach()) if detach else (weight, bias)


class EnsembleLinear(nn.Module):
    """
    ``n_members`` independent linear layers evaluated as one batched matrix multiply.

    :param n_members: ensemble size
    :param in_features: input size
    :param out_features: output size
    """

    def __init__(self, n_members: int, in_features: int, out_features: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(th.empty(n_members, in_features, out_features))
        self.bias = nn.Parameter(th.empty(n_members, 1, out_features))
        # The initialisation of nn.Linear, member by member.
        bound = 1.0 / math.sqrt(in_features)
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: th.Tensor, members: slice = slice(None), detach_params: bool = False) -> th.Tensor:
        """
        :param x: shape ``(batch, in)`` (shared by all members) or ``(members, batch, in)``
        :param members: which members to evaluate
        :param detach_params: use the weights without tracking gradients to them
        :return: shape ``(members, batch, out)``
        """
        weight, bias = _member_parameters(self.weight, self.bias, members, detach_params)
        if x.dim() == 2:
            return th.matmul(x, weight) + bias
        return th.baddbmm(bias, x, weight)


class EnsembleLayerNorm(nn.Module):
    """
    Layer normalisation over the features of each ensemble member, with a scale and shift per member.

    :param n_members: ensemble size
    :param features: the normalised size
    """

    def __init__(self, n_members: int, features: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(th.ones(n_members, 1, features))
        self.bias = nn.Parameter(th.zeros(n_members, 1, features))

    def forward(self, x: th.Tensor, members: slice = slice(None), detach_params: bool = False) -> th.Tensor:
        """
        :param x: shape ``(members, batch, features)``
        :param members: which members ``x`` holds
        :param detach_params: use the scale and shift without tracking gradients to them
        """
        weight, bias = _member_parameters(self.weight, self.bias, members, detach_params)
        return nn.functional.layer_norm(x, x.shape[-1:]) * weight + bias


class VectorCritic(nn.Module):
    """
    An ensemble of vector-valued Q networks ``Q(s, a, w_hat) -> R^n_objectives``, all members in one computation.

    :param input_dim: size of ``[state, action, w_hat]``
    :param n_objectives: number of objectives (the output size)
    :param n_critics: ensemble size
    :param net_arch: hidden widths
    :param layer_norm: normalise each hidden layer before its activation (as ReBRAC's critic): the features stay
        bounded however far an action lies from the data, and so do the values extrapolated there
    """

    def __init__(
        self,
        input_dim: int,
        n_objectives: int,
        n_critics: int = 2,
        net_arch: Sequence[int] = (400,) * 3,
        layer_norm: bool = False,
    ):
        super().__init__()
        widths = [input_dim, *net_arch, n_objectives]
        self.layers = nn.ModuleList(
            EnsembleLinear(n_critics, i, o) for i, o in zip(widths[:-1], widths[1:], strict=True)
        )
        self.norms = nn.ModuleList(EnsembleLayerNorm(n_critics, width) for width in net_arch) if layer_norm else None
        self.n_critics = n_critics

    def forward(self, inputs: th.Tensor, members: slice = slice(None), detach_params: bool = False) -> th.Tensor:
        """
        :param inputs: ``[normalised state, action, w_hat]``, shape ``(batch, input_dim)``
        :param members: the members to evaluate (``slice(0, 1)`` for the first only)
        :param detach_params: block gradients to the critic weights (the actor update)
        :return: shape ``(members, batch, n_objectives)``
        """
        x = inputs
        for index, layer in enumerate(self.layers):
            x = layer(x, members, detach_params)
            if index < len(self.layers) - 1:
                if self.norms is not None:
                    x = self.norms[index](x, members, detach_params)
                x = mish(x)
        return x


def pessimistic_values(values: th.Tensor, preferences: th.Tensor) -> th.Tensor:
    """
    Per sample, the whole vector of the ensemble member whose scalarised value ``w . Q`` is the smallest.

    :param values: the members' vector values, shape ``(members, batch, n_objectives)``
    :param preferences: the preferences ``w`` that scalarise them, shape ``(batch, n_objectives)``
    :return: shape ``(batch, n_objectives)``
    """
    member = (values * preferences).sum(dim=-1).argmin(dim=0)
    return values[member, th.arange(values.shape[1], device=values.device)]


class MSEActor(nn.Module):
    """
    Deterministic actor ``pi(s, w_hat)`` regularised by the squared distance to the data action (TD3+BC).

    :param condition_dim: size of ``[state, w_hat]``
    :param action_dim: action size
    :param net_arch: hidden widths (ReLU)
    """

    def __init__(self, condition_dim: int, action_dim: int, net_arch: Sequence[int] = (400,) * 3) -> None:
        super().__init__()
        self.net = mlp(condition_dim, action_dim, net_arch, nn.ReLU)

    def sample(self, condition: th.Tensor, deterministic: bool = True) -> th.Tensor:
        """The action (the same with or without ``deterministic``)."""
        return th.tanh(self.net(condition))

    def bc_loss(self, condition: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Per-sample ``||pi(s) - a||^2``, averaged over action dimensions (TD3+BC's scale), shape ``(batch,)``."""
        return (self.sample(condition) - actions).pow(2).mean(dim=1)


class CVAEActor(nn.Module):
    """
    A conditional VAE over actions whose decoder is the policy.

    :param condition_dim: size of ``[state, w_hat]``
    :param action_dim: action size
    :param net_arch: hidden widths of encoder and decoder (ReLU)
    :param latent_dim: latent size (``None``: ``2 * action_dim``)
    :param kl_weight: weight of the KL term in the behaviour-cloning loss
    :param latent_clip: latent samples are clipped to ``[-latent_clip, latent_clip]`` when acting
    :param clip_posterior_latents: clip the encoder's latent samples of the behaviour-cloning loss to the same box,
        so that the decoder imitates at the latents it acts with. Off (the paper's ELBO), the encoder collapses
        to the prior and the loss trains the decoder at latents of norm about ``sqrt(latent_dim)``, while the Q
        term and acting use the clipped box or ``z = 0``: at a small eta the decoder then serves the two apart,
        by the latents' norm, and stops imitating where it acts (MOSB HalfCheetah medium, eta 1, 10k steps:
        squared action error at ``w_bc = 1`` 0.53 at ``z = 0`` against 0.04 at posterior latents).
    """

    def __init__(
        self,
        condition_dim: int,
        action_dim: int,
        net_arch: Sequence[int] = (750, 750),
        latent_dim: int | None = None,
        kl_weight: float = 0.5,
        latent_clip: float = 0.5,
        clip_posterior_latents: bool = False,
    ) -> None:
        super().__init__()
        self.clip_posterior_latents = clip_posterior_latents
        self.latent_dim = latent_dim or 2 * action_dim
        self.kl_weight = kl_weight
        self.latent_clip = latent_clip
        self.encoder = mlp(condition_dim + action_dim, 2 * self.latent_dim, net_arch, nn.ReLU)
        self.decoder = mlp(condition_dim + self.latent_dim, action_dim, net_arch, nn.ReLU)

    def decode(self, condition: th.Tensor, latent: th.Tensor) -> th.Tensor:
        """Actions for the given latents."""
        return th.tanh(self.decoder(th.cat((condition, latent), dim=1)))

    def sample(self, condition: th.Tensor, deterministic: bool = False) -> th.Tensor:
        """Decode ``z ~ N(0, I)`` clipped to ``+-latent_clip``, or ``z = 0`` when ``deterministic``."""
        shape = (condition.shape[0], self.latent_dim)
        if deterministic:
            latent = th.zeros(shape, device=condition.device)
        else:
            latent = th.randn(shape, device=condition.device).clamp(-self.latent_clip, self.latent_clip)
        return self.decode(condition, latent)

    def bc_loss(self, condition: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Per-sample reconstruction error plus ``kl_weight`` times the KL to N(0, I), shape ``(batch,)``."""
        mean, log_std = self.encoder(th.cat((condition, actions), dim=1)).chunk(2, dim=1)
        log_std = log_std.clamp(-4.0, 15.0)
        latent = mean + log_std.exp() * th.randn_like(mean)
        if self.clip_posterior_latents:
            latent = latent.clamp(-self.latent_clip, self.latent_clip)
        reconstruction = (self.decode(condition, latent) - actions).pow(2).mean(dim=1)
        kl = -0.5 * (1.0 + 2.0 * log_std - mean.pow(2) - (2.0 * log_std).exp()).mean(dim=1)
        return reconstruction + self.kl_weight * kl


class DiffusionActor(GaussianDiffusion):
    """A diffusion policy over actions conditioned on ``[state, w_hat]``; its BC term is the epsilon loss."""

    def sample(  # type: ignore[override]
        self, condition: th.Tensor, deterministic: bool = False, noise: th.Tensor | None = None
    ) -> th.Tensor:
        """
        One action per row from the reverse chain (the chain is stochastic either way).

        :param condition: shape ``(batch, condition_dim)``
        :param deterministic: ignored
        :param noise: the chain's draws (see :meth:`GaussianDiffusion.sample`); ``None`` draws them
        """
        return super().sample(condition, noise)

    def bc_loss(self, condition: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Per-sample epsilon-prediction loss, shape ``(batch,)``."""
        return self.loss(actions, condition)


class FlowActor(nn.Module):
    """
    Flow Q-learning's pair: a behaviour flow (:class:`~sb3_prmorl.flow.FlowMatching`) and a one-step policy
    ``mu(condition, z)`` that maps noise ``z ~ N(0, I)`` to an action in one pass. The policy acts and takes the Q
    term; the flow only imitates, and ``mu`` is pulled to the flow's Euler output for the same ``z``, so no gradient
    runs through the Euler chain.

    With ``residual``, the policy's action is the flow's Euler output for the same ``z`` plus ``(1 - w_bc)`` times
    the one-step network's correction, so that ``w_bc = 1`` acts as the behaviour flow itself, whatever the Q term
    did to the network (on MOSB Hopper medium the one-step policy fell where its own flow reached the data's front,
    ``docs/benchmarks/mosb.md``). Acting then runs the Euler chain too, ``n_steps`` passes of the velocity network
    more; in training the chain is run for the distillation target anyway. The condition's last entry is ``w_bc``
    (both of :data:`~sb3_prmorl.preferences.PREFERENCE_INPUTS` end with it).

    :param condition_dim: size of ``[state, w_hat]``
    :param action_dim: action size
    :param n_steps: Euler steps of the flow's sampler
    :param hidden_dim: width of the velocity network and of the one-step policy
    :param n_layers: depth of both (GELU)
    :param prediction: what the flow's network outputs, ``"action"`` or FQL's ``"velocity"``
        (:class:`~sb3_prmorl.flow.FlowMatching`)
    :param residual: act as the flow's output plus ``(1 - w_bc)`` times a learned correction
    """

    def __init__(
        self,
        condition_dim: int,
        action_dim: int,
        n_steps: int = DEFAULT_EULER_STEPS,
        hidden_dim: int = 256,
        n_layers: int = 3,
        prediction: str = "action",
        residual: bool = False,
    ) -> None:
        super().__init__()
        self.action_dim = action_dim
        self.residual = residual
        self.flow = FlowMatching(condition_dim, action_dim, n_steps, hidden_dim, n_layers, prediction=prediction)
        self.one_step = mlp(condition_dim + action_dim, action_dim, (hidden_dim,) * n_layers, nn.GELU)

    @property
    def n_steps(self) -> int:
        """Euler steps of the behaviour flow's sampler."""
        return self.flow.n_steps

    def one_step_actions(
        self, condition: th.Tensor, noise: th.Tensor, flow_actions: th.Tensor | None = None
    ) -> th.Tensor:
        """
        The policy's action before the clip to ``[-1, 1]`` (FQL's output layer is linear): ``mu(condition, z)``, or
        with ``residual`` the flow's output plus ``(1 - w_bc)`` times ``mu``'s correction.

        :param flow_actions: the flow's Euler output for this ``z`` where the caller has it (``residual`` only)
        """
        output = self.one_step(th.cat((condition, noise), dim=1))
        if not self.residual:
            return output
        if flow_actions is None:
            with th.no_grad():
                flow_actions = self.flow.sample(condition, noise)
        return flow_actions + (1.0 - condition[:, -1:]) * output

    def sample(self, condition: th.Tensor, deterministic: bool = False, noise: th.Tensor | None = None) -> th.Tensor:
        """
        The policy's action, clipped to ``[-1, 1]``.

        :param condition: shape ``(batch, condition_dim)``
        :param deterministic: act at ``z = 0``, the noise distribution's mode
        :param noise: ``z``, shape ``(batch, action_dim)``; ``None`` draws it from ``N(0, I)`` (or 0)
        """
        if noise is None:
            shape = (condition.shape[0], self.action_dim)
            noise = (
                th.zeros(shape, device=condition.device) if deterministic else th.randn(shape, device=condition.device)
            )
        return self.one_step_actions(condition, noise).clamp(-1.0, 1.0)

    def distillation_loss(self, condition: th.Tensor, noise: th.Tensor) -> th.Tensor:
        """Per-sample ``||pi(s, z) - flow(s, z)||^2`` (mean over action dimensions), the flow's output detached."""
        return self._policy_actions_and_distillation(condition, noise)[1]

    def _policy_actions_and_distillation(self, condition: th.Tensor, noise: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        with th.no_grad():
            target = self.flow.sample(condition, noise)
        actions = self.one_step_actions(condition, noise, target)
        return actions, (actions - target).pow(2).mean(dim=1)

    def bc_loss(self, condition: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """
        Per-sample behaviour-cloning term: the flow's flow-matching loss plus the one-step policy's distillation
        loss, shape ``(batch,)``.

        Both sit under Eq. 14's ``w_bc * eta``, where FQL trains the flow unweighted and weighs only the distillation.
        The two train disjoint networks, and the flow takes no gradient from the Q term, so for the flow the weight
        only scales its loss by a function of its own input ``(s, w, w_bc)``: the regression's minimiser, the data's
        velocity field at each input, stays the same (for a network that can fit it), and Adam cancels the constant
        eta, all but the gradient-norm clip, which the two networks share. One per-sample term keeps the actor loss
        and its logs the same for every regulariser.
        """
        return self.actions_and_bc_loss(condition, actions)[1]

    def actions_and_bc_loss(self, condition: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """
        The actor update's two inputs from one pass of ``mu``, as FQL takes them: the clipped action
        ``pi(s, z)`` for the Q term and :meth:`bc_loss` with the same ``z`` for the distillation (unclipped).

        :param condition: shape ``(batch, condition_dim)``
        :param actions: the data's actions, shape ``(batch, action_dim)``
        :return: the policy's actions ``(batch, action_dim)`` and the per-sample loss ``(batch,)``
        """
        policy_actions, distillation = self._policy_actions_and_distillation(condition, th.randn_like(actions))
        return policy_actions.clamp(-1.0, 1.0), self.flow.loss(actions, condition) + distillation


class OfflineMOPolicy(BasePolicy):
    """
    The base of the preference-conditioned policies of this package: state statistics, an actor (and, where the
    method has one, a vector critic) conditioned on the state and the preference, their optimisers, the saved
    constructor and a safe :meth:`load`. Subclasses build the networks in ``_build``.

    :param observation_space: observation space
    :param action_space: action space (a Box)
    :param lr_schedule: learning-rate schedule
    :param n_objectives: number of objectives
    :param n_critics: critic ensemble size
    :param critic_arch: critic hidden widths (Mish)
    :param critic_layer_norm: layer normalisation in the critic's hidden layers (:class:`VectorCritic`)
    :param actor_kwargs: keyword arguments of the actor class
    :param optimizer_class: optimiser of actor and critic
    :param optimizer_kwargs: its keyword arguments (``None``: ``{"fused": True}`` for Adam)
    """

    actor_class: ClassVar[type[nn.Module]]

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Box,
        lr_schedule: Schedule,
        n_objectives: int = 2,
        n_critics: int = 2,
        critic_arch: Sequence[int] = (400, 400, 400),
        critic_layer_norm: bool = False,
        actor_kwargs: dict[str, Any] | None = None,
        optimizer_class: type[th.optim.Optimizer] = th.optim.Adam,
        optimizer_kwargs: dict[str, Any] | None = None,
    ) -> None:
        if optimizer_kwargs is None and optimizer_class in (th.optim.Adam, th.optim.AdamW):
            # One fused kernel per parameter instead of a dozen element-wise ops: the update's second-largest cost.
            optimizer_kwargs = {"fused": True}
        super().__init__(
            observation_space,
            action_space,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            normalize_images=False,
            squash_output=True,
        )
        if not isinstance(action_space, spaces.Box):
            raise ValueError(f"{type(self).__name__} needs a continuous (Box) action space, got {action_space}")
        self.n_objectives = n_objectives
        self.n_critics = n_critics
        self.critic_arch = list(critic_arch)
        self.critic_layer_norm = bool(critic_layer_norm)
        self.actor_kwargs = dict(actor_kwargs or {})
        self.obs_dim = int(np.prod(observation_space.shape))
        self.action_dim = int(np.prod(action_space.shape))
        self.register_buffer("obs_mean", th.zeros(self.obs_dim))
        self.register_buffer("obs_std", th.ones(self.obs_dim))
        self._build(lr_schedule)

    def _build(self, lr_schedule: Schedule) -> None:
        """Build the networks and their optimisers."""
        raise NotImplementedError

    def _get_constructor_parameters(self) -> dict[str, Any]:
        # Not BaseModel's: it adds normalize_images, which these policies fix rather than take.
        data = dict(
            observation_space=self.observation_space,
            action_space=self.action_space,
            n_objectives=self.n_objectives,
            n_critics=self.n_critics,
            critic_arch=self.critic_arch,
            critic_layer_norm=self.critic_layer_norm,
            actor_kwargs=self.actor_kwargs,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
            lr_schedule=_placeholder_schedule,
        )
        return data

    @classmethod
    def load(cls, path: str, device: th.device | str = "auto", allow_pickle: bool = False) -> OfflineMOPolicy:  # type: ignore[override]
        """
        Load a file of :meth:`save` without running code from it (SB3's own ``load`` uses plain ``torch.load``).

        :param path: the file
        :param device: where to put the policy
        :param allow_pickle: fall back to plain ``torch.load``, which runs whatever the file names: **unsafe for
            files you do not trust**
        :raises ValueError: naming the file and the refused global, or the problem
        """
        return load_policy(cls, path, device, allow_pickle)

    def _build_critic(self, input_dim: int, lr_schedule: Schedule) -> None:
        """The vector critic ensemble with its optimiser, and its target, which follows it by copying only."""

        def critic() -> VectorCritic:
            return VectorCritic(input_dim, self.n_objectives, self.n_critics, self.critic_arch, self.critic_layer_norm)

        self.critic, self.critic_target = critic(), critic()
        self.critic_target.load_state_dict(self.critic.state_dict())
        self.critic_target.requires_grad_(False)
        self.critic_target.train(False)
        self.critic.optimizer = self.optimizer_class(
            self.critic.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs
        )

    # --- inputs -------------------------------------------------------------------------------------------

    def set_observation_statistics(self, mean: np.ndarray, std: np.ndarray) -> None:
        """
        Store the dataset's state statistics; the networks see ``(s - mean) / (std + 1e-3)``.

        :param mean: per-dimension mean, shape ``(obs_dim,)``
        :param std: per-dimension standard deviation, shape ``(obs_dim,)``
        """
        self.obs_mean.copy_(th.as_tensor(np.asarray(mean).reshape(-1), dtype=th.float32))
        self.obs_std.copy_(th.as_tensor(np.asarray(std).reshape(-1), dtype=th.float32) + OBS_STD_EPS)

    def normalize_observation(self, observations: th.Tensor) -> th.Tensor:
        """Z-score raw observations with the stored dataset statistics."""
        return (observations - self.obs_mean) / self.obs_std

    @staticmethod
    def critic_input(conditions: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """The critic's input ``[condition, action]`` from the actor's condition (``[state, w_hat]`` for PRMORL)."""
        return th.cat((conditions, actions), dim=1)

    # --- acting -------------------------------------------------------------------------------------------

    def act(self, conditions: th.Tensor, preferences: th.Tensor, deterministic: bool = True) -> th.Tensor:
        """
        Actions in ``[-1, 1]``.

        :param conditions: the actor's input (PRMORL's ``[normalised state, w_hat]``), shape ``(batch, condition_dim)``
        :param preferences: the objective preferences ``w`` (simplex rows), shape ``(batch, n_objectives)``
        :param deterministic: act deterministically
        """
        return self.actor.sample(conditions, deterministic=deterministic)

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        raise TypeError(
            f"{type(self).__name__} acts for a preference: use the model's predict(observation, preference) "
            "or policy.act(conditions, preferences)"
        )


class PRMORLPolicy(OfflineMOPolicy):
    """
    The base of PRMORL's policies: a preference-conditioned actor and vector critic on ``[state, w_hat]``, their
    targets and optimisers. Subclasses choose the actor (the regulariser). Parameters as :class:`OfflineMOPolicy`.
    """

    #: How the target actor follows the actor: "polyak" (every step, rate tau) or "ema" (Diffusion-QL's schedule).
    actor_target_update: ClassVar[str] = "polyak"
    #: The default behaviour-cloning scale eta on D4MORL (SPEC), used on multi-preference data.
    default_bc_scale: ClassVar[float]
    #: eta on single-preference data (:mod:`sb3_prmorl.settings_from_data`); the CVAE and Diffusion value, for a
    #: policy class that sets none.
    single_preference_bc_scale: ClassVar[float] = 1.0
    #: Actor settings on single-preference data, unless given in ``policy_kwargs["actor_kwargs"]``.
    single_preference_actor_kwargs: ClassVar[dict[str, Any]] = {}
    #: What lambda is taken from on single-preference data (``PRMORL(lambda_from=...)``); the paper's critic values
    #: for a policy class that sets none.
    single_preference_lambda_from: ClassVar[str] = "critic"
    #: The default gradient-norm clip (SPEC).
    default_max_grad_norm: ClassVar[float] = 100.0
    #: The default Adam learning rate of actor and critic (the paper's 3e-4).
    default_learning_rate: ClassVar[float] = 3e-4
    #: The default number of critic updates per actor update (the paper's 2).
    default_policy_delay: ClassVar[int] = 2
    #: Whether a model trained at the behaviour preferences only (theta 0) acts within their range by default
    #: (``PRMORL(act_within_data_preferences=None)``).
    default_act_within_data_preferences: ClassVar[bool] = False

    def _build(self, lr_schedule: Schedule) -> None:
        # The condition is [state, w, w_bc] (or w_hat): one input more than the preference.
        condition_dim = self.obs_dim + self.n_objectives + 1
        critic_dim = condition_dim + self.action_dim
        self.actor = self.actor_class(condition_dim, self.action_dim, **self.actor_kwargs)
        self.actor_target = self.actor_class(condition_dim, self.action_dim, **self.actor_kwargs)
        self.actor_target.load_state_dict(self.actor.state_dict())
        self._build_critic(critic_dim, lr_schedule)
        # Targets are only ever updated by copying, never by gradients.
        self.actor_target.requires_grad_(False)
        self.actor_target.train(False)
        self.actor.optimizer = self.optimizer_class(self.actor.parameters(), lr=lr_schedule(1), **self.optimizer_kwargs)

    def target_actions(self, conditions: th.Tensor) -> th.Tensor:
        """Next actions for the critic target, from the target actor."""
        return self.actor_target.sample(conditions)

    def actions_and_bc_loss(self, conditions: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """
        The actor update's inputs: the actor's actions for the Q term and its per-sample behaviour-cloning loss
        against the data's ``actions``. The two are independent here; a policy whose BC term reuses the acting
        pass (Flow) shares it.
        """
        return self.actor.sample(conditions), self.actor.bc_loss(conditions, actions)


class MSEPolicy(PRMORLPolicy):
    """
    PRMORL with the TD3+BC regulariser: a deterministic actor (3 x 400 ReLU, tanh output) and a squared-error
    behaviour-cloning term. Target actions get TD3's clipped smoothing noise.

    :param target_policy_noise: std of the target smoothing noise
    :param target_noise_clip: clip of the target smoothing noise
    """

    actor_class = MSEActor
    default_bc_scale = 50.0
    # Single-preference data, one seed each: eta 0.5 kept the expected utility above BC(P)'s where eta 0.1 halved it
    # (MOSB HalfCheetah medium, 20 trajectories, 3k steps: 2.39 D / EU 3,972 against 2.30 D / 2,060, BC(P) 1.32 D /
    # 3,846), and held where eta 0.1 collapsed (held-out PGMORL policy: 1.16 D against 0.006 D).
    single_preference_bc_scale = 0.5
    # An actor update at every critic step: equal Hv and EU at 10k steps on HalfCheetah and Swimmer amateur data (3
    # seeds each), ahead early, and 10% more EU on held-out data (README, "Where this differs").
    default_policy_delay = 1

    def __init__(self, *args: Any, target_policy_noise: float = 0.2, target_noise_clip: float = 0.5, **kwargs: Any):
        self.target_policy_noise = target_policy_noise
        self.target_noise_clip = target_noise_clip
        super().__init__(*args, **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(target_policy_noise=self.target_policy_noise, target_noise_clip=self.target_noise_clip)
        return data

    def target_actions(self, conditions: th.Tensor) -> th.Tensor:
        actions = self.actor_target.sample(conditions)
        noise = (th.randn_like(actions) * self.target_policy_noise).clamp(
            -self.target_noise_clip, self.target_noise_clip
        )
        return (actions + noise).clamp(-1.0, 1.0)


class CVAEPolicy(PRMORLPolicy):
    """PRMORL with the CVAE regulariser: encoder and decoder 750-750, latent 2 x act_dim, KL weight 0.5."""

    actor_class = CVAEActor
    default_bc_scale = 200.0
    # Without the latent clip the CVAE policy falls over on MOSB Walker2d medium (0.029e7 against 0.507e7, 3 seeds).
    single_preference_actor_kwargs: ClassVar[dict[str, Any]] = {"clip_posterior_latents": True}


class DiffusionPolicy(PRMORLPolicy):
    """
    PRMORL with the diffusion regulariser (Diffusion-QL): an epsilon-prediction denoiser, T = 5 VP steps. Acting
    draws ``n_action_candidates`` actions per state and keeps the one with the highest ``min_i w . Q_i``
    (deterministic) or samples one in proportion to the softmax of those values (stochastic).

    :param n_action_candidates: number of candidate actions per state when acting
    """

    actor_class = DiffusionActor
    actor_target_update = "ema"
    default_bc_scale = 100.0
    default_max_grad_norm = 5.0
    # At CPU budgets the diffusion behaviour model is what learns slowly: an actor update at every critic step and
    # a rate of 1e-3 took the HalfCheetah amateur front to the data's own within 10,000 steps (README, "Where this
    # differs"). The paper's 3e-4 and 2 stay reachable through PAPER_SETTINGS.
    default_learning_rate = 1e-3
    default_policy_delay = 1
    # Beyond the data's behaviour preferences its samples and the critic's pick fail (acting_range.py, 3 seeds,
    # 21 x 2): acting at the nearest preference inside raised EU 2,155 -> 2,224 (HalfCheetah amateur) and
    # 125 -> 142.5 (Swimmer) at -0.3% Hv on both.
    default_act_within_data_preferences = True

    def __init__(self, *args: Any, n_action_candidates: int = 50, **kwargs: Any) -> None:
        self.n_action_candidates = n_action_candidates
        super().__init__(*args, **kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(n_action_candidates=self.n_action_candidates)
        return data

    #: Candidate rows scored per network call; larger batches are split, so activations stay in cache
    #: (measured on 2 cores: 505 states x 50 candidates in one call ran 2.7x slower than in chunks of 32 states).
    candidate_rows_per_call: ClassVar[int] = 2048

    def act(
        self,
        conditions: th.Tensor,
        preferences: th.Tensor,
        deterministic: bool = True,
        noise: th.Tensor | None = None,
    ) -> th.Tensor:
        """
        Actions in ``[-1, 1]``: the best of ``n_action_candidates`` sampled actions per state (see the class).

        :param conditions: ``[normalised state, preference features]``, shape ``(batch, condition_dim)``
        :param preferences: the objective preferences ``w``, shape ``(batch, n_objectives)``
        :param deterministic: keep the best candidate, rather than sample one by the softmax of the scores
        :param noise: the reverse chains' standard normal draws, shape
            ``(batch, n_action_candidates, n_steps, action_dim)`` (the order of :meth:`GaussianDiffusion.sample`);
            ``None`` draws them from torch's generator
        """
        states_per_call = max(1, self.candidate_rows_per_call // self.n_action_candidates)
        if conditions.shape[0] <= states_per_call:
            return self.act_in_one_call(conditions, preferences, deterministic, noise)
        rows = [slice(start, start + states_per_call) for start in range(0, len(conditions), states_per_call)]
        return th.cat(
            [
                self.act_in_one_call(conditions[r], preferences[r], deterministic, None if noise is None else noise[r])
                for r in rows
            ]
        )

    def act_in_one_call(
        self,
        conditions: th.Tensor,
        preferences: th.Tensor,
        deterministic: bool = True,
        noise: th.Tensor | None = None,
    ) -> th.Tensor:
        """:meth:`act` with every candidate of every state in one reverse chain and one critic call."""
        batch, n = conditions.shape[0], self.n_action_candidates
        repeated = conditions.repeat_interleave(n, dim=0)
        candidates = self.actor.sample(repeated, noise=None if noise is None else noise.flatten(0, 1))
        # Scored in float32 even under bfloat16 autocast: a state's candidates differ in value by about 0.5 on a
        # scale of 100, where bfloat16's 8-bit mantissa steps by 0.5, so bf16 scores choose almost at random among
        # the best (measured on a trained HalfCheetah policy: 45% of choices agree with float32 scoring; 93% with
        # bf16 sampling and float32 scoring).
        with th.autocast(conditions.device.type, enabled=False):
            values = self.critic(self.critic_input(repeated, candidates.float()))  # (critics, batch * n, objectives)
        scores = (values * preferences.repeat_interleave(n, dim=0)).sum(dim=-1).min(dim=0).values.view(batch, n)
        if deterministic:
            choice = scores.argmax(dim=1)
        else:
            choice = th.multinomial(F.softmax(scores, dim=1), 1).squeeze(1)
        return candidates.view(batch, n, -1)[th.arange(batch, device=conditions.device), choice]


class FlowPolicy(PRMORLPolicy):
    """
    PRMORL with a flow regulariser after Flow Q-learning (FQL; Park, Li and Levine, ICML 2025), a departure from
    the paper: a behaviour flow learned by flow matching (5 Euler steps; its network predicts the clean action) and
    a one-step policy ``mu(s, w_hat, z)`` distilled from it, both 3 x 256 GELU (FQL's activation) on ``[state,
    preference features]``. The Q term and acting use ``mu`` alone: one forward pass per state, at ``z = 0`` when
    deterministic and ``z ~ N(0, I)`` otherwise. The behaviour term ``L_bc`` is the flow-matching loss plus the
    distillation loss ``||mu(s, z) - flow(s, z)||^2``. On single-preference data, with eta and ``lambda_from`` left to
    the data, it trains with eta 0.1 and lambda from the data's discounted returns
    (:mod:`sb3_prmorl.settings_from_data`).
    """

    actor_class = FlowActor
    # An unmeasured lead on multi-preference data: the distillation term is a squared action error on MSE's scale
    # (the flow-matching term trains another network and barely moves the balance), so MSE's D4MORL eta.
    default_bc_scale = 50.0
    # On single-preference data, eta 0.1 with lambda from the data's returns (a trade-off that does not drift as the
    # critic's values grow), where it was eta 1 with the critic's lambda until 2026-12-25. MOSB medium, 3 seeds
    # (docs/benchmarks/mosb.md): Walker2d 0.81e7 at 20k and 0.69e7 at 35k against 0.35e7 at 20k; Hopper 1.32e7 at
    # 20k against 1.18e7 at 5k (one seed 1.17e7 at 20k); HalfCheetah 1.53e7 at 10k against 1.19e7. On
    # Hopper its fronts swing from seed to seed before 20k (0.12 to 1.36e7 at 5k and 10k).
    single_preference_bc_scale = 0.1
    single_preference_lambda_from = "returns"
    # FQL updates its actor at every critic step; so do the MSE and Diffusion defaults here.
    default_policy_delay = 1

    def actions_and_bc_loss(self, conditions: th.Tensor, actions: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        # One pass of mu serves the Q term and the distillation, for the same noise (FQL's actor loss).
        return self.actor.actions_and_bc_loss(conditions, actions)
