"""PRMORL: policy-regularized offline multi-objective RL (Lin et al., AAMAS 2024) as an SB3 algorithm."""

from __future__ import annotations

import io
import json
import math
import os
import pathlib
import time
import zipfile
from collections import deque
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common import utils
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback, ProgressBarCallback
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from torch.nn.utils import clip_grad_norm_

from sb3_prmorl.buffers import OfflineMOBuffer
from sb3_prmorl.data.dataset import MODataset
from sb3_prmorl.policies import CVAEPolicy, DiffusionPolicy, MSEPolicy, PRMORLPolicy
from sb3_prmorl.preferences import augment_preferences, check_preferences

SelfPRMORL = TypeVar("SelfPRMORL", bound="PRMORL")

#: Written into every saved model, so that ``load`` can tell a PRMORL file from any other zip.
MODEL_FORMAT_VERSION = 1


class CosineSchedule:
    """
    Cosine learning-rate decay from ``initial_value`` to 0 over one call of ``learn`` (SB3 schedule protocol).

    :param initial_value: the learning rate at the start
    """

    def __init__(self, initial_value: float) -> None:
        self.initial_value = float(initial_value)

    def __call__(self, progress_remaining: float) -> float:
        return self.initial_value * 0.5 * (1.0 + math.cos(math.pi * (1.0 - progress_remaining)))

    def __repr__(self) -> str:
        return f"CosineSchedule({self.initial_value})"


class GradientStepProgressBar(ProgressBarCallback):
    """SB3's progress bar, advanced by one per gradient step (offline learning has no env steps)."""

    def _on_step(self) -> bool:
        self.pbar.update(1)
        return True


class PRMORL(OffPolicyAlgorithm):
    """
    Policy-regularized Offline Multi-objective RL: one preference-conditioned policy learned from a fixed dataset
    of trajectories with unknown behaviour preferences.

    Paper: Lin, Q., et al. "Policy-regularized Offline Multi-objective Reinforcement Learning", AAMAS 2024.
    The critic is an ensemble of vector Q networks trained with scalarised targets; the actor minimises
    ``mean[-(1 - w_bc) * lambda * w . Q(s, pi(s, w_hat), w_hat) + w_bc * eta * L_bc]`` with
    ``lambda = 1 / mean|w . Q|``; the behaviour-cloning weight ``w_bc`` is an extra preference dimension
    (``w_hat = ((1 - w_bc) w, w_bc)``), so it can be tuned per preference at deployment (:meth:`adapt_weight`).

    ``learn(total_timesteps)`` counts gradient steps; it never steps an environment.

    :param policy: ``"MSEPolicy"``, ``"CVAEPolicy"``, ``"DiffusionPolicy"`` or a :class:`PRMORLPolicy` subclass
    :param env: optional environment (an instance or a Gymnasium id) with a vector ``reward_space``; used to check
        the dataset's spaces and as the default environment of evaluation and adaptation. ``None``: the spaces
        come from the dataset.
    :param dataset: the offline data: an :class:`~sb3_prmorl.data.MODataset` or a path to a dataset file
        (the format is detected). May be left out to build a model that is given data later
        (:meth:`set_dataset`), for example after :meth:`load`.
    :param learning_rate: Adam learning rate of actor and critic, a float or an SB3 schedule
    :param cosine_lr: decay a float ``learning_rate`` to 0 along a cosine over each ``learn`` call
    :param batch_size: transitions per gradient step
    :param tau: Polyak rate of the target networks
    :param gamma: discount factor (0.995 suits 500-step episodes)
    :param theta: PrefID filtering threshold of ``P(w | tau)``: 0 trains each transition at its trajectory's
        behaviour preference only, >= 0.5 at any preference
    :param bc_scale: the behaviour-cloning scale eta; ``None`` takes the policy's D4MORL default
        (Diffusion 100, CVAE 200, MSE 50)
    :param bc_weight_min: w_bc is drawn from ``U(bc_weight_min, 1)`` in training and adapted within that range
    :param default_bc_weight: the w_bc that ``predict`` uses before :meth:`adapt_weight` has been called
    :param policy_delay: one actor (and target) update every ``policy_delay`` critic updates
    :param max_grad_norm: gradient-norm clip of actor and critic; ``None`` takes the policy's default
        (Diffusion 5, others 100)
    :param n_critics: size of the critic ensemble
    :param n_diffusion_steps: denoising steps T of the Diffusion policy
    :param n_action_candidates: actions sampled per state by the Diffusion policy when acting
    :param ema_decay: EMA decay of the Diffusion policy's target actor
    :param ema_start: gradient step after which the Diffusion target actor starts to follow the actor
    :param ema_every: gradient steps between EMA updates
    :param use_dataset_preferences: train with the dataset's stored behaviour preferences instead of the
        ``R(tau) / ||R(tau)||_1`` estimate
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
    }
    policy: PRMORLPolicy
    replay_buffer: OfflineMOBuffer | None  # type: ignore[assignment]

    def __init__(
        self,
        policy: str | type[PRMORLPolicy],
        env: GymEnv | str | None = None,
        dataset: MODataset | str | os.PathLike | None = None,
        learning_rate: float | Schedule = 3e-4,
        cosine_lr: bool = True,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.995,
        theta: float = 0.0,
        bc_scale: float | None = None,
        bc_weight_min: float = 0.2,
        default_bc_weight: float = 0.5,
        policy_delay: int = 2,
        max_grad_norm: float | None = None,
        n_critics: int = 2,
        n_diffusion_steps: int = 5,
        n_action_candidates: int = 50,
        ema_decay: float = 0.995,
        ema_start: int = 1000,
        ema_every: int = 5,
        use_dataset_preferences: bool = False,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        if cosine_lr and isinstance(learning_rate, (int, float)):
            learning_rate = CosineSchedule(learning_rate)
        super().__init__(
            policy,
            env,
            learning_rate,
            buffer_size=0,
            learning_starts=0,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            monitor_wrapper=False,
            seed=seed,
            sde_support=False,
            supported_action_spaces=(spaces.Box,),
        )
        if not 0.0 <= bc_weight_min < 1.0:
            raise ValueError(f"bc_weight_min must lie in [0, 1), got {bc_weight_min}")
        if not bc_weight_min <= default_bc_weight <= 1.0:
            raise ValueError(f"default_bc_weight must lie in [bc_weight_min, 1], got {default_bc_weight}")
        if policy_delay < 1:
            raise ValueError(f"policy_delay must be >= 1, got {policy_delay}")
        self.theta = theta
        self.bc_scale = bc_scale
        self.bc_weight_min = bc_weight_min
        self.default_bc_weight = default_bc_weight
        self.policy_delay = policy_delay
        self.max_grad_norm = max_grad_norm
        self.n_critics = n_critics
        self.n_diffusion_steps = n_diffusion_steps
        self.n_action_candidates = n_action_candidates
        self.ema_decay = ema_decay
        self.ema_start = ema_start
        self.ema_every = ema_every
        self.use_dataset_preferences = use_dataset_preferences
        self.prmorl_format_version = MODEL_FORMAT_VERSION
        #: Adapted behaviour-cloning weights per preference (set by :meth:`adapt_weight`), or ``None``.
        self.bc_weights: Any = None
        self.dataset: MODataset | None = None
        self.replay_buffer = None
        self.n_objectives: int | None = None
        self.env_id: str | None = self._env_id(self.env)

        if dataset is not None:
            self.dataset = self._check_dataset(self._as_dataset(dataset))
            self.n_objectives = self.dataset.n_objectives
            self.env_id = self.env_id or self.dataset.env_id
            if self.env is None:
                self.observation_space = self.dataset.observation_space
                self.action_space = self.dataset.action_space
                self.n_envs = 1
        elif self.env is not None:
            self.n_objectives = self._env_n_objectives(self.env)
        if _init_setup_model:
            if self.dataset is None and self.n_objectives is None:
                raise ValueError("PRMORL needs a dataset (or an env with a vector reward_space) to know its spaces")
            self._setup_model()

    # --- set-up -------------------------------------------------------------------------------------------

    @staticmethod
    def _as_dataset(dataset: MODataset | str | os.PathLike) -> MODataset:
        if isinstance(dataset, MODataset):
            return dataset
        if isinstance(dataset, (str, os.PathLike)):
            from sb3_prmorl.data.loading import load_dataset

            return load_dataset(dataset)
        raise TypeError(f"dataset must be a MODataset or a path, got {type(dataset).__name__}")

    @staticmethod
    def _env_id(env: Any) -> str | None:
        if env is None:
            return None
        specs = env.get_attr("spec") if hasattr(env, "get_attr") else [getattr(env, "spec", None)]
        return specs[0].id if specs and specs[0] is not None else None

    @staticmethod
    def _env_n_objectives(env: Any) -> int | None:
        reward_spaces = env.get_attr("reward_space") if hasattr(env, "get_attr") else [env.reward_space]
        return int(reward_spaces[0].shape[0])

    def _check_dataset(self, dataset: MODataset) -> MODataset:
        """Validate the dataset and check it against the env's (or the model's) spaces."""
        dataset.validate(str(dataset.metadata.get("source", "dataset")))
        if not hasattr(self, "observation_space"):
            return dataset  # no env and no model yet: the dataset defines the spaces
        obs_shape, act_shape = self.observation_space.shape, self.action_space.shape
        if (dataset.obs_dim,) != tuple(obs_shape):
            raise ValueError(
                f"The dataset's observations have shape ({dataset.obs_dim},), the env's/model's {obs_shape}"
            )
        if (dataset.act_dim,) != tuple(act_shape):
            raise ValueError(f"The dataset's actions have shape ({dataset.act_dim},), the env's/model's {act_shape}")
        assert isinstance(self.action_space, spaces.Box)
        if not (
            np.allclose(dataset.action_low, self.action_space.low)
            and np.allclose(dataset.action_high, self.action_space.high)
        ):
            raise ValueError(
                f"The dataset's action bounds [{dataset.action_low}, {dataset.action_high}] differ from the "
                f"env's/model's [{self.action_space.low}, {self.action_space.high}]"
            )
        n_objectives = self.n_objectives
        if n_objectives is None and self.env is not None:
            try:
                n_objectives = self._env_n_objectives(self.env)
            except AttributeError as error:
                raise ValueError(f"The env {self.env_id} has no vector reward_space") from error
        if n_objectives is not None and dataset.n_objectives != n_objectives:
            raise ValueError(f"The dataset has {dataset.n_objectives} objectives, the env/model {n_objectives}")
        return dataset

    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        kwargs: dict[str, Any] = {"n_objectives": self.n_objectives, "n_critics": self.n_critics}
        if issubclass(self.policy_class, DiffusionPolicy):
            kwargs["n_action_candidates"] = self.n_action_candidates
            kwargs["actor_kwargs"] = {"n_steps": self.n_diffusion_steps}
        kwargs.update(self.policy_kwargs)
        self.policy = self.policy_class(self.observation_space, self.action_space, self.lr_schedule, **kwargs)
        self.policy = self.policy.to(self.device)
        self._create_aliases()
        if self.dataset is not None:
            observations = self.dataset.observations
            self.policy.set_observation_statistics(observations.mean(axis=0), observations.std(axis=0))
            self._build_buffer()

    def _create_aliases(self) -> None:
        self.actor = self.policy.actor
        self.actor_target = self.policy.actor_target
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target

    def _build_buffer(self) -> None:
        assert self.dataset is not None
        self.replay_buffer = OfflineMOBuffer(
            self.dataset,
            obs_mean=self.policy.obs_mean.cpu().numpy(),
            obs_std=self.policy.obs_std.cpu().numpy(),
            device=self.device,
            theta=self.theta,
            bc_weight_min=self.bc_weight_min,
            use_dataset_preferences=self.use_dataset_preferences,
            seed=self.seed,
        )

    def set_dataset(self, dataset: MODataset | str | os.PathLike) -> None:
        """
        Give the model (new) training data, keeping its networks and its state statistics.

        :param dataset: an :class:`~sb3_prmorl.data.MODataset` or a path to a dataset file
        """
        self.dataset = self._check_dataset(self._as_dataset(dataset))
        self.env_id = self.env_id or self.dataset.env_id
        self._build_buffer()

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
        eta, clip = self.resolved_bc_scale, self.resolved_max_grad_norm
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch = self.replay_buffer.sample(batch_size)
            conditions = th.cat((batch.observations, batch.augmented_preferences), dim=1)
            next_conditions = th.cat((batch.next_observations, batch.augmented_preferences), dim=1)

            with th.no_grad():
                next_actions = self.policy.target_actions(next_conditions)
                next_values = self.critic_target(self.policy.critic_input(next_conditions, next_actions))
                # Per sample, the whole vector of the target critic whose scalarised value is smaller.
                pessimistic = (next_values * batch.preferences).sum(dim=-1).argmin(dim=0)
                next_value = next_values[pessimistic, th.arange(batch_size, device=self.device)]
                target = batch.rewards + self.gamma * (1.0 - batch.dones) * next_value

            values = self.critic(self.policy.critic_input(conditions, batch.actions))
            critic_loss = (values - target).pow(2).mean(dim=(1, 2)).sum()
            self.critic.optimizer.zero_grad(set_to_none=True)
            critic_loss.backward()
            clip_grad_norm_(self.critic.parameters(), clip)
            self.critic.optimizer.step()
            self.logger.record_mean("train/critic_loss", critic_loss.item())
            self.logger.record_mean("train/q_mean", values.mean().item())

            if self._n_updates % self.policy_delay == 0:
                policy_actions = self.actor.sample(conditions)
                # The first critic scores the actor (TD3+BC); its weights get no gradient from this loss.
                q_policy = self.critic(
                    self.policy.critic_input(conditions, policy_actions), members=slice(0, 1), detach_params=True
                )[0]
                utility = (q_policy * batch.preferences).sum(dim=1)
                scale = 1.0 / utility.abs().mean().detach().clamp_min(1e-8)
                bc_loss = self.actor.bc_loss(conditions, batch.actions)
                bc_weight = batch.bc_weights.squeeze(1)
                actor_loss = (-(1.0 - bc_weight) * scale * utility + bc_weight * eta * bc_loss).mean()
                self.actor.optimizer.zero_grad(set_to_none=True)
                actor_loss.backward()
                clip_grad_norm_(self.actor.parameters(), clip)
                self.actor.optimizer.step()
                self._update_targets()
                self.logger.record_mean("train/actor_loss", actor_loss.item())
                self.logger.record_mean("train/bc_loss", bc_loss.mean().item())
                self.logger.record_mean("train/lambda", scale.item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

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

    def _setup_learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        reset_num_timesteps: bool = True,
        tb_log_name: str = "run",
        progress_bar: bool = False,
    ) -> tuple[int, BaseCallback]:
        # SB3's version resets the env; offline learning never touches it.
        self.start_time = time.time_ns()
        if self.ep_info_buffer is None or reset_num_timesteps:
            self.ep_info_buffer = deque(maxlen=self._stats_window_size)
            self.ep_success_buffer = deque(maxlen=self._stats_window_size)
        if reset_num_timesteps:
            self.num_timesteps = 0
        else:
            total_timesteps += self.num_timesteps
        self._total_timesteps = total_timesteps
        self._num_timesteps_at_start = self.num_timesteps
        if not self._custom_logger:
            self._logger = utils.configure_logger(self.verbose, self.tensorboard_log, tb_log_name, reset_num_timesteps)
        return total_timesteps, self._init_callback(callback, progress_bar)

    def _init_callback(self, callback: MaybeCallback, progress_bar: bool = False) -> BaseCallback:
        if isinstance(callback, list):
            callback = CallbackList(callback)
        if not isinstance(callback, BaseCallback):
            callback = ConvertCallback(callback)
        if progress_bar:
            callback = CallbackList([callback, GradientStepProgressBar()])
        callback.init_callback(self)
        return callback

    def learn(
        self: SelfPRMORL,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1000,
        tb_log_name: str = "PRMORL",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfPRMORL:
        """
        Train for ``total_timesteps`` gradient steps on the dataset.

        :param total_timesteps: number of gradient (critic) steps
        :param callback: SB3 callback(s), called once per gradient step
        :param log_interval: gradient steps between two dumps of the logger (0: never)
        :param tb_log_name: name of the tensorboard run
        :param reset_num_timesteps: start counting from 0 (and restart the learning-rate schedule)
        :param progress_bar: show a progress bar (tqdm and rich)
        """
        if self.replay_buffer is None:
            raise RuntimeError("PRMORL has no dataset to learn from: pass dataset=... or call set_dataset()")
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        callback.on_training_start(locals(), globals())
        while self.num_timesteps < total_timesteps:
            self._update_current_progress_remaining(self.num_timesteps, self._total_timesteps)
            self.train(gradient_steps=1, batch_size=self.batch_size)
            self.num_timesteps += 1
            callback.update_locals(locals())
            if not callback.on_step():
                break
            if log_interval > 0 and self.num_timesteps % log_interval == 0:
                self._dump_logs()
        callback.on_training_end()
        return self

    def _dump_logs(self) -> None:
        elapsed = max((time.time_ns() - self.start_time) / 1e9, 1e-9)
        self.logger.record("time/gradient_steps", self.num_timesteps)
        self.logger.record("time/steps_per_second", int((self.num_timesteps - self._num_timesteps_at_start) / elapsed))
        self.logger.record("time/time_elapsed", int(elapsed), exclude="tensorboard")
        self.logger.dump(step=self.num_timesteps)

    # --- acting -------------------------------------------------------------------------------------------

    def predict_batch(
        self,
        observations: np.ndarray,
        preferences: np.ndarray,
        bc_weights: np.ndarray,
        deterministic: bool = True,
    ) -> np.ndarray:
        """
        The fast path of :meth:`predict`, without checks: one network call for the whole batch.

        :param observations: raw observations, shape ``(batch, obs_dim)``
        :param preferences: simplex rows, shape ``(batch, n_objectives)``
        :param bc_weights: behaviour-cloning weights, shape ``(batch,)``
        :param deterministic: act deterministically
        :return: actions in the env's bounds, shape ``(batch, act_dim)``
        """
        self.policy.set_training_mode(False)
        with th.no_grad():
            obs = th.as_tensor(np.asarray(observations, dtype=np.float32), device=self.device)
            prefs = th.as_tensor(np.asarray(preferences, dtype=np.float32), device=self.device)
            weights = th.as_tensor(np.asarray(bc_weights, dtype=np.float32), device=self.device)
            conditions = th.cat((self.policy.normalize_observation(obs), augment_preferences(prefs, weights)), dim=1)
            actions = self.policy.act(conditions, prefs, deterministic=deterministic).cpu().numpy()
        return self.policy.unscale_action(actions)

    def bc_weights_for(self, preferences: np.ndarray, bc_weight: float | np.ndarray | None = None) -> np.ndarray:
        """
        The w_bc used for each preference: ``bc_weight`` if given, else the adapted weights of
        :meth:`adapt_weight` (interpolated for unseen preferences), else ``default_bc_weight``.

        :param preferences: simplex rows, shape ``(batch, n_objectives)``
        :param bc_weight: a float, one per row, or ``None``
        :return: shape ``(batch,)``
        """
        n = len(preferences)
        if bc_weight is None:
            if self.bc_weights is not None:
                return np.asarray(self.bc_weights.lookup(preferences), dtype=np.float64)
            return np.full(n, self.default_bc_weight)
        weights = np.asarray(bc_weight, dtype=np.float64).reshape(-1)
        if weights.size == 1:
            weights = np.full(n, weights[0])
        if weights.shape != (n,):
            raise ValueError(f"bc_weight must be a float or one value per row ({n}), got shape {np.shape(bc_weight)}")
        if not np.all(np.isfinite(weights)) or np.any((weights < 0) | (weights > 1)):
            raise ValueError(f"bc_weight must lie in [0, 1], got {weights[~((weights >= 0) & (weights <= 1))][:3]}")
        return weights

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
        :raises ValueError: on a wrong observation shape or preference length, NaN or negative entries
        """
        obs = np.asarray(observation, dtype=np.float32)
        obs_dim = self.policy.obs_dim
        single = obs.ndim == 1
        if obs.shape[-1:] != (obs_dim,) or obs.ndim not in (1, 2):
            raise ValueError(f"observation must have shape ({obs_dim},) or (batch, {obs_dim}), got {obs.shape}")
        obs = obs.reshape(-1, obs_dim)
        if not np.all(np.isfinite(obs)):
            raise ValueError("observation contains NaN or inf")
        prefs = check_preferences(preference, self.policy.n_objectives)
        if len(prefs) == 1:
            prefs = np.repeat(prefs, len(obs), axis=0)
        elif len(prefs) != len(obs):
            raise ValueError(f"got {len(prefs)} preferences for {len(obs)} observations")
        actions = self.predict_batch(obs, prefs, self.bc_weights_for(prefs, bc_weight), deterministic)
        return (actions[0] if single else actions), None

    # --- saving -------------------------------------------------------------------------------------------

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "dataset", "actor", "actor_target", "critic", "critic_target"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "actor.optimizer", "critic.optimizer"], []

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfPRMORL],
        path: str | pathlib.Path | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: th.device | str = "auto",
        dataset: MODataset | str | os.PathLike | None = None,
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        **kwargs: Any,
    ) -> SelfPRMORL:
        """
        Load a model saved by :meth:`save`; the dataset is not in the file, so pass ``dataset`` to go on training.

        :param path: the zip file
        :param env: an environment to attach (its spaces are checked)
        :param device: where to put the networks
        :param dataset: training data to attach (its spaces are checked; the saved state statistics are kept)
        :param custom_objects: SB3's replacements for objects that cannot be deserialised
        :param print_system_info: print the system info stored in the file
        :param force_reset: SB3's flag, kept for compatibility
        :param kwargs: attributes to change on the loaded model
        :raises ValueError: when the file is not a PRMORL model
        """
        cls._check_model_file(path)
        model = super().load(
            path,
            env=env,
            device=device,
            custom_objects=custom_objects,
            print_system_info=print_system_info,
            force_reset=force_reset,
            **kwargs,
        )
        if dataset is not None:
            model.set_dataset(dataset)
        return model

    @staticmethod
    def _check_model_file(path: str | pathlib.Path | io.BufferedIOBase) -> None:
        if not isinstance(path, (str, pathlib.Path)):
            return
        file = pathlib.Path(path)
        if not file.exists() and file.with_suffix(".zip").exists():
            file = file.with_suffix(".zip")
        if not file.exists():
            raise FileNotFoundError(f"{path}: no such model file")
        if not zipfile.is_zipfile(file):
            raise ValueError(f"{file} is not a PRMORL model: not a zip file")
        with zipfile.ZipFile(file) as archive:
            if "data" not in archive.namelist():
                raise ValueError(f"{file} is not a PRMORL model: it has no 'data' entry")
            data = json.loads(archive.read("data"))
        if "prmorl_format_version" not in data:
            raise ValueError(f"{file} is not a PRMORL model (an SB3 model of another algorithm?)")
        if data["prmorl_format_version"] > MODEL_FORMAT_VERSION:
            raise ValueError(
                f"{file} was saved by a newer sb3-prmorl (model format {data['prmorl_format_version']}, "
                f"this version reads up to {MODEL_FORMAT_VERSION})"
            )
