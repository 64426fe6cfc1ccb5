"""PRMORL: policy-regularized offline multi-objective RL (Lin et al., AAMAS 2024) as an SB3 algorithm."""

from __future__ import annotations

import logging
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule
from torch.nn.utils import clip_grad_norm_

from sb3_prmorl.acting_range import ActingRangeChoice, choose_acting_range
from sb3_prmorl.adaptation import adapt_bc_weights
from sb3_prmorl.bc_weights import DEFAULT_BC_WEIGHT_MIN, BCWeightTable, resolve_bc_weights
from sb3_prmorl.buffers import PreferenceBatch
from sb3_prmorl.data.dataset import MODataset
from sb3_prmorl.diffusion import DEFAULT_DIFFUSION_STEPS
from sb3_prmorl.export import export_onnx
from sb3_prmorl.flow import DEFAULT_EULER_STEPS
from sb3_prmorl.offline import OfflineMOAlgorithm
from sb3_prmorl.policies import (
    CVAEPolicy,
    DiffusionPolicy,
    FlowPolicy,
    MSEPolicy,
    PRMORLPolicy,
    pessimistic_values,
)
from sb3_prmorl.preferences import PREFERENCE_INPUTS, clip_preferences, preference_features
from sb3_prmorl.settings_from_data import choose_policy_settings

logger = logging.getLogger(__name__)

#: How the critic ensemble scores the actor's actions in its Q term (``PRMORL(actor_value=...)``).
ACTOR_VALUES = ("first", "min", "mean")
#: What lambda, the Q term's normaliser, is taken from (``PRMORL(lambda_from=...)``).
LAMBDA_SOURCES = ("critic", "returns")


def _chain_steps(
    name: str,
    given: int | None,
    default: int,
    actor_steps: int | None,
    policy_class: type[PRMORLPolicy],
    chain_policy: type[PRMORLPolicy],
) -> int:
    """
    The sampling chain's step count: ``given``, else ``policy_kwargs["actor_kwargs"]["n_steps"]`` where the policy
    has that chain, else the default. Both given and different is an error, so the attribute is what the actor runs.
    """
    if not issubclass(policy_class, chain_policy):
        actor_steps = None
    if given is not None and actor_steps is not None and int(given) != int(actor_steps):
        raise ValueError(
            f"{name}={given} and policy_kwargs['actor_kwargs']['n_steps']={actor_steps} disagree: give one of them"
        )
    steps = given if given is not None else actor_steps if actor_steps is not None else default
    if int(steps) != steps or steps < 1:
        raise ValueError(f"{name} must be a positive integer, got {steps!r}")
    return int(steps)


class PRMORL(OfflineMOAlgorithm):
    """
    Policy-regularized Offline Multi-objective RL: one preference-conditioned policy learned from a fixed dataset
    of trajectories with unknown behaviour preferences.

    Paper: Lin, Q., et al. "Policy-regularized Offline Multi-objective Reinforcement Learning", AAMAS 2024.
    The critic is an ensemble of vector Q networks trained with scalarised targets; the actor minimises
    ``mean[-(1 - w_bc) * lambda * w . Q(s, pi(s, w_hat), w_hat) + w_bc * eta * L_bc]`` with
    ``lambda = 1 / mean|w . Q|`` (or the data's returns: ``lambda_from``); the behaviour-cloning weight ``w_bc`` is
    an extra preference dimension (``w_hat = ((1 - w_bc) w, w_bc)``), so it can be tuned per preference at
    deployment (:meth:`adapt_weight`).

    ``learn(total_timesteps)`` counts gradient steps; it never steps an environment.

    :param policy: ``"MSEPolicy"``, ``"CVAEPolicy"``, ``"DiffusionPolicy"``, ``"FlowPolicy"`` (after Flow
        Q-learning, not in the paper) or a :class:`PRMORLPolicy` subclass
    :param env: optional environment (an instance or a Gymnasium id) with a vector ``reward_space``; used to check
        the dataset's spaces and as the default environment of evaluation and adaptation. ``None``: the spaces
        come from the dataset.
    :param dataset: the offline data: an :class:`~sb3_prmorl.data.MODataset` or a path to a dataset file
        (the format is detected). May be left out to build a model that is given data later
        (:meth:`set_dataset`), for example after :meth:`load`.
    :param learning_rate: Adam learning rate of actor and critic, a float or an SB3 schedule; ``None`` takes the
        policy's default (``default_learning_rate``: Diffusion 1e-3, others 3e-4)
    :param lr_decay_steps: decay a float ``learning_rate`` to 0 along a cosine over this many gradient steps
        (however they are split into ``learn`` calls); ``None`` keeps it constant
    :param batch_size: transitions per gradient step
    :param tau: Polyak rate of the target networks
    :param gamma: discount factor (0.995 suits 500-step episodes)
    :param n_steps: the critic targets sum this many rewards along the data's trajectories before they bootstrap
        (SB3's ``n_steps``; :func:`~sb3_prmorl.buffers.n_step_transitions`). With the target network's Polyak
        rate ``tau``, values reach about ``n_steps / tau`` steps ahead per ``1 / tau`` gradient steps, so more
        steps let a short run's critic foresee a fall; the later steps follow the data's actions. 1: the paper's
        one-step target
    :param critic_bc_scale: ReBRAC's critic-side behaviour penalty (beta_critic, in reward units): the critic
        target's bootstrapped value is lowered, in every objective, by ``critic_bc_scale * ||a' - a'_data||^2``,
        the squared distance of the target action from the data's action at the bootstrap state (none where the
        data end there). 0 (the default, the paper's): no penalty
    :param theta: PrefID filtering threshold of ``P(w | tau)``: 0 trains each transition at its trajectory's
        behaviour preference only, >= 0.5 at any preference. ``None`` (the default) chooses it from the data
        (:mod:`sb3_prmorl.settings_from_data`): 1 on single-preference data, 0 on multi-preference data
    :param bc_scale: the behaviour-cloning scale eta. ``None`` (the default) chooses it from the data: the
        policy's ``single_preference_bc_scale`` on single-preference data, its D4MORL ``default_bc_scale``
        (Diffusion 100, CVAE 200, MSE 50) on multi-preference data. The choice of either is logged in one line
        (``logging`` at INFO, and printed with ``verbose >= 1``) and kept in :attr:`settings_from_data`
    :param bc_weight_min: w_bc is drawn from ``U(bc_weight_min, 1)`` in training and adapted within that range
    :param default_bc_weight: the w_bc that ``predict`` uses before :meth:`adapt_weight` has been called
    :param preference_input: how the networks see the preference and w_bc: ``"separate"`` feeds ``(w, w_bc)``,
        ``"augmented"`` the paper's ``w_hat = ((1 - w_bc) w, w_bc)`` (see
        :func:`~sb3_prmorl.preferences.preference_features`)
    :param policy_delay: one actor (and target) update every ``policy_delay`` critic updates; ``None`` takes the
        policy's default (``default_policy_delay``: MSE, Diffusion and Flow 1, CVAE 2)
    :param max_grad_norm: gradient-norm clip of actor and critic; ``None`` takes the policy's default
        (Diffusion 5, others 100)
    :param n_critics: size of the critic ensemble
    :param actor_value: which of the ensemble's values ``w . Q`` the actor's Q term climbs: ``"first"`` the first
        critic's (TD3+BC's and the paper's), ``"min"`` the lowest member's per sample (SAC-N's pessimism: with more
        critics, actions far from the data, where the members disagree, are worth less), ``"mean"`` their mean
    :param lambda_from: what lambda normalises the Q term by: ``"critic"`` (the paper's, TD3+BC's)
        ``1 / mean|w . Q(s, pi)|`` over the batch, which shrinks as the critic's values grow during training, so
        the Q term's pull against imitation weakens as it trains on; ``"returns"``: ``1 / mean|w . G|`` of the
        batch, with ``G`` the data's own discounted returns from its states
        (:func:`~sb3_prmorl.buffers.discounted_returns_to_go`), the values a critic of the data converges to,
        fixed from the first step, so that the trade-off ``eta`` sets stays the same however long it trains.
        ``None`` (the default) chooses it with eta: the policy's ``single_preference_lambda_from`` on
        single-preference data where eta is left to the data too (Flow: ``"returns"``), else ``"critic"``
    :param n_diffusion_steps: denoising steps T of the Diffusion policy; ``None``:
        ``policy_kwargs["actor_kwargs"]["n_steps"]`` where given, else
        :data:`~sb3_prmorl.diffusion.DEFAULT_DIFFUSION_STEPS` (the paper's 5); given both ways, the two must agree
    :param n_action_candidates: actions sampled per state by the Diffusion policy when acting
    :param n_flow_steps: Euler steps of the Flow policy's behaviour flow (FQL takes 10; 5 gave the same fronts on
        D4MORL HalfCheetah amateur, 3 seeds, at 1.2 times the steps per second:
        :data:`~sb3_prmorl.flow.DEFAULT_EULER_STEPS`); ``None``: ``policy_kwargs["actor_kwargs"]["n_steps"]`` where
        given, else that default. Given both ways with different values, the model refuses to build
    :param ema_decay: EMA decay of the Diffusion policy's target actor
    :param ema_start: gradient step after which the Diffusion target actor starts to follow the actor
    :param ema_every: gradient steps between EMA updates
    :param use_dataset_preferences: train with the dataset's stored behaviour preferences instead of the
        ``R(tau) / ||R(tau)||_1`` estimate
    :param act_within_data_preferences: act at each target preference with the networks given the nearest
        preference within the range of the data's behaviour preferences (per objective), keeping the target's
        ``w_bc``. Trained with theta 0, actor and critic have seen only those preferences; beyond them the
        Diffusion policy's samples and its critic's pick fail (see the README, "Benchmarks"). ``None`` (the
        default) turns it on for a policy whose ``default_act_within_data_preferences`` says so (Diffusion)
        when it trains at the behaviour preferences only (theta 0), and off otherwise
    :param use_bf16: run the network passes of training and acting under bfloat16 autocast (losses, optimiser
        state and parameters stay float32). ``None`` (the default) turns it on where bfloat16 is fast
        (:func:`sb3_prmorl.precision.bf16_is_fast`: a CPU with AMX or AVX512-BF16, a GPU of compute capability
        8.0 or more) and off elsewhere; ``False`` always trains and acts in float32. The choice is made on the
        machine that runs the model, so a model saved with ``None`` follows the machine it is loaded on.
    :param compile_update: compile the update's critic and actor losses (their forward and backward passes) with
        ``torch.compile``. On a 2-core CPU this gives the Diffusion policy about 1.2x the gradient steps per
        second, and MSE and CVAE nothing (``benchmarks/speed.py --compile``), after a one-off compilation of about
        30 s at the first ``train`` call (torch caches it on disk for later runs). Needs a C++ compiler on a CPU.
        Acting is never compiled.
    :param policy_kwargs: further keyword arguments of the policy
    :param tensorboard_log: tensorboard log folder
    :param verbose: 0 silent, 1 training logs on stdout
    :param seed: seed of every random generator involved
    :param device: ``"auto"`` (CUDA where available), ``"cpu"``, ``"cuda"``...
    :param _init_setup_model: build the networks at construction
    """

    policy_aliases: ClassVar[dict[str, type[PRMORLPolicy]]] = {
        "MSEPolicy": MSEPolicy,
        "CVAEPolicy": CVAEPolicy,
        "DiffusionPolicy": DiffusionPolicy,
        "FlowPolicy": FlowPolicy,
    }
    #: The networks take the behaviour-cloning weight ``w_bc`` (``predict_batch``'s ``bc_weights``).
    takes_bc_weight: ClassVar[bool] = True
    policy: PRMORLPolicy

    def __init__(
        self,
        policy: str | type[PRMORLPolicy],
        env: GymEnv | str | None = None,
        dataset: MODataset | str | os.PathLike | None = None,
        learning_rate: float | Schedule | None = None,
        lr_decay_steps: int | None = None,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.995,
        n_steps: int = 1,
        critic_bc_scale: float = 0.0,
        theta: float | None = None,
        bc_scale: float | None = None,
        bc_weight_min: float = DEFAULT_BC_WEIGHT_MIN,
        default_bc_weight: float = 0.5,
        preference_input: str = "separate",
        policy_delay: int | None = None,
        max_grad_norm: float | None = None,
        n_critics: int = 2,
        actor_value: str = "first",
        lambda_from: str | None = None,
        n_diffusion_steps: int | None = None,
        n_action_candidates: int = 50,
        n_flow_steps: int | None = None,
        ema_decay: float = 0.995,
        ema_start: int = 1000,
        ema_every: int = 5,
        use_dataset_preferences: bool = False,
        act_within_data_preferences: bool | None = None,
        use_bf16: bool | None = None,
        compile_update: bool = False,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        # An unknown name gets the base defaults here and SB3's error below.
        policy_class = self.policy_aliases.get(policy, PRMORLPolicy) if isinstance(policy, str) else policy
        if learning_rate is None:
            learning_rate = policy_class.default_learning_rate
        if policy_delay is None:
            policy_delay = policy_class.default_policy_delay
        super().__init__(
            policy,
            env,
            dataset,
            learning_rate,
            lr_decay_steps=lr_decay_steps,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            n_steps=n_steps,
            theta=theta,
            use_dataset_preferences=use_dataset_preferences,
            use_bf16=use_bf16,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            seed=seed,
            device=device,
        )
        if not 0.0 <= bc_weight_min < 1.0:
            raise ValueError(f"bc_weight_min must lie in [0, 1), got {bc_weight_min}")
        if not bc_weight_min <= default_bc_weight <= 1.0:
            raise ValueError(f"default_bc_weight must lie in [bc_weight_min, 1], got {default_bc_weight}")
        if preference_input not in PREFERENCE_INPUTS:
            raise ValueError(f"preference_input must be one of {PREFERENCE_INPUTS}, got {preference_input!r}")
        if policy_delay < 1:
            raise ValueError(f"policy_delay must be >= 1, got {policy_delay}")
        if not critic_bc_scale >= 0.0:
            raise ValueError(f"critic_bc_scale must be >= 0, got {critic_bc_scale}")
        self.critic_bc_scale = float(critic_bc_scale)
        self.bc_scale = bc_scale
        self.bc_weight_min = bc_weight_min
        self.default_bc_weight = default_bc_weight
        #: The behaviour-cloning weights adapted per preference by :meth:`adapt_weight`, or ``None``.
        self.bc_weights: BCWeightTable | None = None
        self.preference_input = preference_input
        self.policy_delay = policy_delay
        self.max_grad_norm = max_grad_norm
        if actor_value not in ACTOR_VALUES:
            raise ValueError(f"actor_value must be one of {ACTOR_VALUES}, got {actor_value!r}")
        self.n_critics = n_critics
        self.actor_value = actor_value
        if lambda_from is not None and lambda_from not in LAMBDA_SOURCES:
            raise ValueError(f"lambda_from must be one of {LAMBDA_SOURCES} or None, got {lambda_from!r}")
        self.lambda_from = lambda_from
        actor_steps = (policy_kwargs or {}).get("actor_kwargs", {}).get("n_steps")
        self.n_diffusion_steps = _chain_steps(
            "n_diffusion_steps", n_diffusion_steps, DEFAULT_DIFFUSION_STEPS, actor_steps, policy_class, DiffusionPolicy
        )
        self.n_action_candidates = n_action_candidates
        self.n_flow_steps = _chain_steps(
            "n_flow_steps", n_flow_steps, DEFAULT_EULER_STEPS, actor_steps, policy_class, FlowPolicy
        )
        self.ema_decay = ema_decay
        self.ema_start = ema_start
        self.ema_every = ema_every
        #: ``None`` until theta is known (given, or chosen from the data): see :meth:`_choose_settings_from_data`.
        self.act_within_data_preferences = act_within_data_preferences
        #: What :meth:`_choose_settings_from_data` chose from the training data and why
        #: (:meth:`~sb3_prmorl.settings_from_data.SettingsFromData.to_dict`), or ``None`` before any data.
        self.settings_from_data: dict[str, Any] | None = None
        self._resolve_act_within_data_preferences()
        self.compile_update = compile_update
        # Built at the first compiled update; never saved (a compiled function is tied to this process).
        self._compiled_losses: tuple[Callable[..., Any], Callable[..., Any]] | None = None
        #: Per objective, the lowest and the highest weight among the training data's behaviour preferences.
        self.data_preference_range: list[list[float]] | None = None
        if _init_setup_model:
            self._setup_model()

    @property
    def n_action_candidates(self) -> int:
        """Actions the Diffusion policy samples per state when acting; a new value takes effect at once."""
        return self.__dict__["n_action_candidates"]

    @n_action_candidates.setter
    def n_action_candidates(self, value: int) -> None:
        if int(value) != value or value < 1:
            raise ValueError(f"n_action_candidates must be a positive integer, got {value!r}")
        # Kept in the instance dict under its own name, so that model files (SB3 saves ``__dict__``) and
        # ``load(..., n_action_candidates=...)`` (which updates it) read and write it as a plain attribute.
        self.__dict__["n_action_candidates"] = int(value)
        if isinstance(getattr(self, "policy", None), DiffusionPolicy):
            self.policy.n_action_candidates = int(value)

    def _policy_kwargs(self) -> dict[str, Any]:
        kwargs: dict[str, Any] = {"n_objectives": self.n_objectives, "n_critics": self.n_critics}
        if issubclass(self.policy_class, DiffusionPolicy):
            kwargs["n_action_candidates"] = self.n_action_candidates
            kwargs["actor_kwargs"] = {"n_steps": self.n_diffusion_steps}
        elif issubclass(self.policy_class, FlowPolicy):
            kwargs["actor_kwargs"] = {"n_steps": self.n_flow_steps}
        actor_kwargs = {**kwargs.get("actor_kwargs", {}), **self.policy_kwargs.get("actor_kwargs", {})}
        kwargs.update(self.policy_kwargs)
        if actor_kwargs:
            # policy_kwargs' actor settings add to the step count rather than drop it.
            kwargs["actor_kwargs"] = actor_kwargs
        return kwargs

    def _buffer_kwargs(self) -> dict[str, Any]:
        return {
            "bc_weight_min": self.bc_weight_min,
            "next_actions": self.critic_bc_scale > 0.0,
            "returns_to_go": self.lambda_from == "returns",
        }

    def _setup_model(self) -> None:
        # The CVAE's latent clip is an actor setting, so the data choose before the networks are built.
        if self.dataset is not None:
            self._choose_settings_from_data()
        super()._setup_model()

    def _choose_settings_from_data(self) -> None:
        """
        Fill in theta, eta, lambda's source and actor settings left to the data (``None``), from the first data the
        model is given; a model keeps its choice after (in its file too), whatever data it is given later.
        """
        if self.settings_from_data is not None:
            return
        assert self.dataset is not None
        actor_kwargs = dict(self.policy_kwargs.get("actor_kwargs", {}))
        choice = choose_policy_settings(
            self.policy_class,
            self.dataset.trajectory_returns(),
            theta=self.theta,
            bc_scale=self.bc_scale,
            actor_kwargs=actor_kwargs,
            lambda_from=self.lambda_from,
        )
        self.theta, self.bc_scale, self.lambda_from = choice.theta, choice.bc_scale, choice.lambda_from
        if choice.actor_kwargs:
            self.policy_kwargs = {**self.policy_kwargs, "actor_kwargs": {**actor_kwargs, **choice.actor_kwargs}}
        self.settings_from_data = choice.to_dict()
        self._resolve_act_within_data_preferences()
        logger.info("PRMORL settings from the data: %s", choice.summary())
        if self.verbose >= 1:
            print(f"PRMORL settings from the data: {choice.summary()}")

    def _resolve_act_within_data_preferences(self) -> None:
        # With theta > 0 the networks train beyond the data's preferences, and clipping would undo that.
        if self.act_within_data_preferences is None and self.theta is not None:
            self.act_within_data_preferences = self.policy_class.default_act_within_data_preferences and (
                self.theta == 0.0
            )

    def _build_buffer(self) -> None:
        if self.settings_from_data is None:
            self._choose_settings_from_data()
            # A model built before it saw data (set_dataset) has its actor already: it follows the choice.
            for name, value in (self.settings_from_data or {}).get("actor_kwargs", {}).items():
                setattr(self.policy.actor, name, value)
                setattr(self.policy.actor_target, name, value)
        super()._build_buffer()
        anchors = self.replay_buffer.trajectory_preferences
        self.data_preference_range = [anchors.min(dim=0).values.tolist(), anchors.max(dim=0).values.tolist()]

    def acting_preferences(self, preferences: np.ndarray) -> np.ndarray:
        """
        The preferences the networks act with: with ``act_within_data_preferences``, each moved into the range of
        the training data's behaviour preferences (:func:`~sb3_prmorl.preferences.clip_preferences`), else the
        given array itself (no copy: ``predict_batch`` calls this at every step).

        :param preferences: simplex rows, shape ``(batch, n_objectives)``
        """
        if not self.act_within_data_preferences or self.data_preference_range is None:
            return preferences
        low, high = (th.as_tensor(bound, dtype=th.float32) for bound in self.data_preference_range)
        return clip_preferences(th.as_tensor(np.asarray(preferences, dtype=np.float32)), low, high).numpy()

    def _create_aliases(self) -> None:
        self.actor = self.policy.actor
        self.actor_target = self.policy.actor_target
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target

    @property
    def resolved_bc_scale(self) -> float:
        """eta: the given ``bc_scale`` or the policy's default."""
        return self.policy.default_bc_scale if self.bc_scale is None else float(self.bc_scale)

    @property
    def resolved_max_grad_norm(self) -> float:
        """The given ``max_grad_norm`` or the policy's default."""
        return self.policy.default_max_grad_norm if self.max_grad_norm is None else float(self.max_grad_norm)

    # --- training -----------------------------------------------------------------------------------------

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        """
        Run ``gradient_steps`` critic updates, with an actor update every ``policy_delay`` of them.

        :param gradient_steps: number of critic updates
        :param batch_size: transitions per update
        """
        if self.replay_buffer is None:
            raise RuntimeError("PRMORL has no dataset to train on: pass dataset=... or call set_dataset()")
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer, self.critic.optimizer])
        clip = self.resolved_max_grad_norm
        critic_loss_of, actor_loss_of = self._loss_functions()
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch = self.replay_buffer.sample(batch_size)
            conditions = self._conditions(batch.observations, batch.preferences, batch.bc_weights)

            with self._autocast():
                critic_loss, q_mean = critic_loss_of(batch, conditions)
            self.critic.optimizer.zero_grad(set_to_none=True)
            critic_loss.backward()
            clip_grad_norm_(self.critic.parameters(), clip)
            self.critic.optimizer.step()
            self.logger.record_mean("train/critic_loss", critic_loss.item())
            self.logger.record_mean("train/q_mean", q_mean.item())

            if self._n_updates % self.policy_delay == 0:
                with self._autocast():
                    actor_loss, bc_loss, scale = actor_loss_of(batch, conditions)
                self.actor.optimizer.zero_grad(set_to_none=True)
                actor_loss.backward()
                clip_grad_norm_(self.actor.parameters(), clip)
                self.actor.optimizer.step()
                self._update_targets()
                self.logger.record_mean("train/actor_loss", actor_loss.item())
                self.logger.record_mean("train/bc_loss", bc_loss.item())
                self.logger.record_mean("train/lambda", scale.item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    def _loss_functions(self) -> tuple[Callable[..., Any], Callable[..., Any]]:
        """The critic and actor loss functions of an update: compiled with ``compile_update``, else as written."""
        if not self.compile_update:
            return self._critic_loss, self._actor_loss
        if self._compiled_losses is None:
            self._compiled_losses = (th.compile(self._critic_loss), th.compile(self._actor_loss))
        return self._compiled_losses

    def _conditions(self, observations: th.Tensor, preferences: th.Tensor, bc_weights: th.Tensor) -> th.Tensor:
        """The actor's input ``[normalised state, preference features]`` (see ``preference_input``)."""
        return th.cat((observations, preference_features(preferences, bc_weights, self.preference_input)), dim=1)

    @th.no_grad()
    def _critic_target(self, batch: PreferenceBatch) -> th.Tensor:
        """
        The vector target ``y = r + gamma (1 - terminal) Q'(s', a')`` of every sample (with ``n_steps``, the
        discounted rewards of those steps and ``gamma ** n_steps``), with ``a'`` from the target
        actor and ``Q'`` the whole vector of the target critic whose scalarised value ``w . Q'`` is the smallest;
        with ``critic_bc_scale``, ``Q'`` less the penalty on ``a'``'s distance from the data's next action.

        :return: shape ``(batch, n_objectives)``
        """
        next_conditions = self._conditions(batch.next_observations, batch.preferences, batch.bc_weights)
        next_actions = self.policy.target_actions(next_conditions)
        next_values = self.critic_target(self.policy.critic_input(next_conditions, next_actions)).float()
        next_value = pessimistic_values(next_values, batch.preferences)
        if self.critic_bc_scale > 0.0:
            # The same amount off every objective lowers w . Q' by it at every preference (w sums to 1).
            distance = (next_actions.float() - batch.next_actions).pow(2).sum(dim=1, keepdim=True)
            next_value = next_value - self.critic_bc_scale * batch.next_action_mask * distance
        return batch.rewards + batch.discounts * (1.0 - batch.dones) * next_value

    def _critic_loss(self, batch: PreferenceBatch, conditions: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        """The critics' squared error against :meth:`_critic_target`, and their mean Q."""
        target = self._critic_target(batch)
        values = self.critic(self.policy.critic_input(conditions, batch.actions)).float()
        return (values - target).pow(2).mean(dim=(1, 2)).sum(), values.detach().mean()

    def _actor_loss(self, batch: PreferenceBatch, conditions: th.Tensor) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """Eq. 14: ``mean[-(1 - w_bc) lambda w . Q(s, pi) + w_bc eta L_bc]``, with its BC term and lambda."""
        policy_actions, bc_loss = self.policy.actions_and_bc_loss(conditions, batch.actions)
        # The critics' weights get no gradient from this loss; only the members that score the actor are run.
        members = slice(0, 1) if self.actor_value == "first" else slice(None)
        q_policy = self.critic(
            self.policy.critic_input(conditions, policy_actions), members=members, detach_params=True
        ).float()
        utilities = (q_policy * batch.preferences).sum(dim=2)
        utility = utilities.min(dim=0).values if self.actor_value == "min" else utilities.mean(dim=0)
        if self.lambda_from == "returns":
            reference = (batch.returns_to_go * batch.preferences).sum(dim=1)
        else:
            reference = utility.detach()
        scale = 1.0 / reference.abs().mean().clamp_min(1e-8)
        bc_loss = bc_loss.float()
        bc_weight = batch.bc_weights.squeeze(1)
        loss = (-(1.0 - bc_weight) * scale * utility + bc_weight * self.resolved_bc_scale * bc_loss).mean()
        return loss, bc_loss.detach().mean(), scale

    def _update_targets(self) -> None:
        """Polyak-average the critic target (and the actor target, unless it follows an EMA schedule)."""
        with th.no_grad():
            critic_params = list(self.critic.parameters())
            th._foreach_lerp_(list(self.critic_target.parameters()), critic_params, self.tau)
            if self.policy.actor_target_update == "polyak":
                th._foreach_lerp_(list(self.actor_target.parameters()), list(self.actor.parameters()), self.tau)
            elif self._n_updates >= self.ema_start and self._n_updates % self.ema_every < self.policy_delay:
                # Diffusion-QL's EMA every ema_every steps after ema_start (checked at actor steps only).
                th._foreach_lerp_(
                    list(self.actor_target.parameters()), list(self.actor.parameters()), 1.0 - self.ema_decay
                )

    # --- acting -------------------------------------------------------------------------------------------

    def predict_batch(
        self,
        observations: np.ndarray,
        preferences: np.ndarray,
        bc_weights: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> np.ndarray:
        """
        The fast path of :meth:`predict`, without checks: one network call for the whole batch.

        :param observations: raw observations, shape ``(batch, obs_dim)``
        :param preferences: simplex rows, shape ``(batch, n_objectives)``
        :param bc_weights: behaviour-cloning weights, shape ``(batch,)``; ``None``: :meth:`bc_weights_for`
        :param deterministic: act deterministically
        :return: actions in the env's bounds, shape ``(batch, act_dim)``
        """
        if bc_weights is None:
            bc_weights = self.bc_weights_for(preferences)
        weights = th.as_tensor(np.asarray(bc_weights, dtype=np.float32), device=self.device)

        def conditions(observations: th.Tensor, preferences: th.Tensor) -> th.Tensor:
            return self._conditions(self.policy.normalize_observation(observations), preferences, weights)

        # w_bc stays that of the target preference, which adaptation tuned it for.
        return self._act_batch(observations, self.acting_preferences(preferences), conditions, deterministic)

    def predict_values(
        self,
        observations: np.ndarray,
        actions: np.ndarray,
        preferences: np.ndarray,
        bc_weights: np.ndarray | None = None,
    ) -> np.ndarray:
        """
        The critic's vector value ``Q(s, a, w_hat)`` of state-action pairs: of the ensemble's critics, the one
        whose scalarised value ``w . Q`` is the smallest, as the critic target takes it. For diagnosis (does the
        critic foresee the returns that follow?), not for acting.

        :param observations: raw observations, shape ``(batch, obs_dim)``
        :param actions: actions in the env's bounds, shape ``(batch, act_dim)``
        :param preferences: simplex rows, shape ``(batch, n_objectives)``
        :param bc_weights: behaviour-cloning weights, shape ``(batch,)``; ``None``: :meth:`bc_weights_for`
        :return: one value per objective, shape ``(batch, n_objectives)``, float32
        """
        if bc_weights is None:
            bc_weights = self.bc_weights_for(preferences)
        self.policy.set_training_mode(False)
        with th.no_grad():
            obs = th.as_tensor(np.asarray(observations, dtype=np.float32), device=self.device)
            prefs = th.as_tensor(np.asarray(preferences, dtype=np.float32), device=self.device)
            weights = th.as_tensor(np.asarray(bc_weights, dtype=np.float32), device=self.device)
            scaled = th.as_tensor(self.policy.scale_action(np.asarray(actions, dtype=np.float32)), device=self.device)
            conditions = self._conditions(self.policy.normalize_observation(obs), prefs, weights)
            values = self.critic(self.policy.critic_input(conditions, scaled)).float()
            return pessimistic_values(values, prefs).cpu().numpy()

    def bc_weights_for(self, preferences: np.ndarray, bc_weight: float | np.ndarray | None = None) -> np.ndarray:
        """
        The w_bc used for each preference: ``bc_weight`` if given, else the adapted weights of
        :meth:`adapt_weight` (interpolated for unseen preferences), else ``default_bc_weight``.

        :param preferences: simplex rows, shape ``(batch, n_objectives)``
        :param bc_weight: a float, one per row, or ``None``
        :return: shape ``(batch,)``
        :raises ValueError: for a wrong shape or a weight outside [0, 1]
        """
        return resolve_bc_weights(self, preferences, bc_weight)

    def predict(  # type: ignore[override]
        self,
        observation: np.ndarray,
        preference: np.ndarray | list[float],
        bc_weight: float | np.ndarray | None = None,
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """
        Act for a preference.

        :param observation: one observation ``(obs_dim,)`` or a batch ``(batch, obs_dim)``
        :param preference: one preference of length ``n_objectives`` (for every row) or one per row; normalised
            to sum to 1
        :param bc_weight: the behaviour-cloning weight w_bc. ``None`` uses the weights adapted by
            :meth:`adapt_weight` for this preference (interpolated between adapted preferences) or, before any
            adaptation, ``default_bc_weight``
        :param deterministic: act deterministically
        :return: the action(s), shaped like the observation's batch, and ``None`` (SB3's recurrent-state slot)
        :raises ValueError: on a wrong observation shape or preference length, NaN or negative entries, or a
            ``bc_weight`` outside [0, 1]
        """
        obs, prefs = self._check_inputs(observation, preference)
        actions = self.predict_batch(obs, prefs, self.bc_weights_for(prefs, bc_weight), deterministic)
        return (actions[0] if np.ndim(observation) == 1 else actions), None

    # --- deployment -------------------------------------------------------------------------------------

    def adapt_weight(
        self,
        env: GymEnv | str | None = None,
        preference: np.ndarray | list[float] | None = None,
        n_iterations: int | None = None,
        n_trajectories: int | None = None,
        method: str = "gradient",
        replace: bool = False,
        **kwargs: Any,
    ) -> np.ndarray:
        """
        Regularization Weight Adaptation (the paper's Algorithm 2): tune w_bc for each target preference from a few
        trajectories, all preferences' trajectories of an iteration in one batched rollout.

        The weights are kept in :attr:`bc_weights` (merged with earlier adaptations unless ``replace``, newer
        values winning at the same preference), so that ``predict(obs, preference)`` uses them, interpolated
        between adapted preferences; ``save``/``load`` keep them.

        :param env: an env id or env; ``None`` uses the model's env, else the dataset's env id
        :param preference: one preference or one per row; ``None`` is the evaluation grid (101 for 2 objectives)
        :param n_iterations: iterations N of the gradient method (``None``: 3, the paper's)
        :param n_trajectories: trajectories K per preference and iteration (``None``: 10, the paper's)
        :param method: ``"gradient"`` (Algorithm 2), ``"oracle"`` (a grid of 20 weights, the best kept) or
            ``"fixed"`` (``fixed_weight=...`` everywhere)
        :param replace: drop the weights of earlier adaptations rather than merge with them (after more training
            they belong to another policy)
        :param kwargs: further options of :func:`sb3_prmorl.adaptation.adapt_bc_weights` (``seed``, the method's
            settings, the rollout settings)
        :return: the adapted w_bc, one per preference
        """
        for name, value in (("n_iterations", n_iterations), ("n_trajectories", n_trajectories)):
            if value is not None:
                kwargs[name] = value
        table = adapt_bc_weights(
            self,
            self.env if env is None and self.env is not None else env,
            preference,
            method=method,
            **kwargs,
        )
        adapted = table.weights.copy()
        if self.bc_weights is not None and not replace:
            old = self.bc_weights
            # Keep the earlier preferences that this adaptation did not revisit.
            kept = ~np.any(np.all(np.isclose(old.preferences[:, None], table.preferences[None]), axis=2), axis=1)
            table = BCWeightTable(
                np.concatenate((old.preferences[kept], table.preferences)),
                np.concatenate((old.weights[kept], table.weights)),
                metadata=table.metadata,
            )
        self.bc_weights = table
        return adapted

    def choose_acting_range(
        self,
        env: GymEnv | str | None = None,
        preference: np.ndarray | list[float] | None = None,
        n_trajectories: int = 10,
        seed: int = 0,
        **kwargs: Any,
    ) -> ActingRangeChoice:
        """
        Choose :attr:`act_within_data_preferences` from a few trajectories: the target preferences beyond the
        data's range run in both modes, and the one with the higher mean utility is kept
        (:func:`sb3_prmorl.acting_range.choose_acting_range`; best after :meth:`adapt_weight`). ``save`` keeps it.

        :param env: an env id or env; ``None`` uses the model's env, else the dataset's env id
        :param preference: one preference or one per row; ``None`` is the evaluation grid
        :param n_trajectories: episodes per preference beyond the range and mode
        :param seed: seed of the episode resets
        :param kwargs: rollout options (``max_steps``, ``env_kwargs``, ``backend``, ...)
        :return: the choice and the utilities it rests on
        """
        return choose_acting_range(
            self,
            self.env if env is None and self.env is not None else env,
            preference,
            n_trajectories=n_trajectories,
            seed=seed,
            **kwargs,
        )

    def export_onnx(self, path: str | os.PathLike[str]) -> Path:
        """
        Write the deterministic acting of :meth:`predict` as an ONNX graph, in float32 (needs the ``onnx`` extra).

        Inputs: ``observation`` (raw, ``(batch, obs_dim)``), ``preference`` (``(batch, n_objectives)``, rows
        normalised inside), ``bc_weight`` (``(batch,)``) and, for the Diffusion policy, ``noise``
        (``(batch, n_action_candidates, n_diffusion_steps, act_dim)``, standard normal); output ``action`` in the
        env's bounds. Details in :mod:`sb3_prmorl.export`.

        :param path: the ``.onnx`` file to write
        :return: the path written
        :raises ValueError: for a policy class whose acting the graph cannot reproduce
        :raises ImportError: when ``onnx`` or ``onnxscript`` is missing
        """
        return export_onnx(self, path)

    # --- saving -------------------------------------------------------------------------------------------

    def _upgrade_loaded(self, format_version: int) -> None:
        # Format 1 predates preference_input: those models were trained on the paper's w_hat.
        if format_version < 2:
            self.preference_input = "augmented"
        # Format 3 predates settings chosen from the data: its None eta meant the policy's D4MORL default.
        if format_version < 4 and self.bc_scale is None:
            self.bc_scale = self.policy_class.default_bc_scale
        # Files older than act_within_data_preferences (format 1 and early format 2) acted at the target preference.
        if format_version < 4 and self.act_within_data_preferences is None:
            self.act_within_data_preferences = False

    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(),
            "actor",
            "actor_target",
            "critic",
            "critic_target",
            "_compiled_losses",
        ]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "actor.optimizer", "critic.optimizer"], []
