"""The offline multi-objective algorithm base: dataset, spaces, the gradient-step learn loop, predict, save/load.

The checks and safe reading of model files are in :mod:`sb3_prmorl.persistence`.

PRMORL and the baselines share it, so that every method trains on the same data and serves
``predict(observation, preference)`` the same way.
"""

from __future__ import annotations

import io
import math
import os
import pathlib
import time
from collections import deque
from collections.abc import Callable
from typing import Any, ClassVar, TypeVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common import utils
from stable_baselines3.common.callbacks import BaseCallback, CallbackList, ConvertCallback, ProgressBarCallback
from stable_baselines3.common.logger import Logger
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule

from sb3_prmorl.buffers import OfflineMOBuffer, check_n_steps
from sb3_prmorl.data.dataset import MODataset
from sb3_prmorl.envs import env_spec
from sb3_prmorl.persistence import MODEL_FORMAT_VERSION, read_model_file
from sb3_prmorl.precision import bf16_is_fast
from sb3_prmorl.preferences import check_preferences

SelfOfflineMOAlgorithm = TypeVar("SelfOfflineMOAlgorithm", bound="OfflineMOAlgorithm")


def cosine_decay(initial_value: float, gradient_steps: int, decay_steps: int) -> float:
    """
    The learning rate after ``gradient_steps`` of a cosine decay from ``initial_value`` to 0 over ``decay_steps``
    (0 after that).

    :param initial_value: the learning rate at step 0
    :param gradient_steps: gradient steps taken so far in the model's life
    :param decay_steps: length of the decay
    """
    fraction = min(gradient_steps / decay_steps, 1.0)
    return initial_value * 0.5 * (1.0 + math.cos(math.pi * fraction))


class GradientStepProgressBar(ProgressBarCallback):
    """SB3's progress bar, advanced by one per gradient step (offline learning has no env steps)."""

    def _on_step(self) -> bool:
        self.pbar.update(1)
        return True


class OfflineMOAlgorithm(OffPolicyAlgorithm):
    """
    An offline, preference-conditioned SB3 algorithm over a :class:`~sb3_prmorl.data.MODataset`.

    ``learn(total_timesteps)`` counts gradient steps and never steps an environment. Subclasses define
    ``policy_aliases``, :meth:`train` and :meth:`predict_batch`, and call :meth:`_setup_model` at the end of
    their ``__init__``.

    :param policy: a policy alias or class
    :param env: optional environment (an instance or a Gymnasium id) with a vector ``reward_space``; used to check
        the dataset's spaces and as the default environment of evaluation. ``None``: the spaces come from the data.
    :param dataset: an :class:`~sb3_prmorl.data.MODataset` or a path to a dataset file (format detected); may be
        left out and given later with :meth:`set_dataset` (for example after :meth:`load`)
    :param learning_rate: learning rate, a float or an SB3 schedule
    :param lr_decay_steps: decay a float ``learning_rate`` to 0 along a cosine over this many gradient steps of the
        model's life, however they are split into ``learn`` calls; ``None`` keeps it constant
    :param batch_size: transitions per gradient step
    :param tau: Polyak rate of target networks
    :param gamma: discount factor
    :param n_steps: the critic targets look this many steps ahead along the data's trajectories (SB3's
        ``n_steps``, see :func:`~sb3_prmorl.buffers.n_step_transitions`); 1 is the one-step target
    :param theta: PrefID threshold of the buffer's ``P(w | tau)``; ``None`` leaves it to a subclass to choose
        from the data before the buffer is built
    :param use_dataset_preferences: sample around the dataset's stored behaviour preferences instead of the
        ``R(tau) / ||R(tau)||_1`` estimate
    :param use_bf16: run the network passes under bfloat16 autocast where a subclass wraps them in
        :meth:`_autocast` (acting always; training in PRMORL and MO-CQL). ``None`` turns it on where bfloat16 is
        fast (:func:`sb3_prmorl.precision.bf16_is_fast`), decided on the machine that runs the model; the base
        default ``False`` keeps float32 for the algorithms that do not expose it (BC(P), MORvS(P))
    :param policy_kwargs: keyword arguments of the policy
    :param tensorboard_log: tensorboard log folder
    :param verbose: 0 silent, 1 training logs on stdout
    :param seed: seed of every random generator involved
    :param device: ``"auto"`` (CUDA where available), ``"cpu"``, ``"cuda"``...
    """

    replay_buffer: OfflineMOBuffer | None  # type: ignore[assignment]
    #: The buffer built over the dataset; a subclass may extend it (MORvS adds returns-to-go).
    buffer_class: ClassVar[type[OfflineMOBuffer]] = OfflineMOBuffer

    def __init__(
        self,
        policy: str | type,
        env: GymEnv | str | None,
        dataset: MODataset | str | os.PathLike | None,
        learning_rate: float | Schedule,
        lr_decay_steps: int | None = None,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.995,
        n_steps: int = 1,
        theta: float | None = 0.0,
        use_dataset_preferences: bool = False,
        use_bf16: bool | None = False,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
    ) -> None:
        if lr_decay_steps is not None:
            if not isinstance(learning_rate, (int, float)):
                raise ValueError("lr_decay_steps needs a float learning_rate, not a schedule")
            if lr_decay_steps < 1:
                raise ValueError(f"lr_decay_steps must be >= 1 or None, got {lr_decay_steps}")
        n_steps = check_n_steps(n_steps)
        self.lr_decay_steps = lr_decay_steps
        super().__init__(
            policy,
            env,
            learning_rate,
            buffer_size=0,
            learning_starts=0,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            n_steps=n_steps,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            monitor_wrapper=False,
            seed=seed,
            sde_support=False,
            supported_action_spaces=(spaces.Box,),
        )
        if theta is not None and theta < 0:
            raise ValueError(f"theta must be >= 0, got {theta}")
        self.theta = theta
        self.use_dataset_preferences = use_dataset_preferences
        self.use_bf16 = use_bf16
        self.prmorl_format_version = MODEL_FORMAT_VERSION
        self.algorithm_name = type(self).__name__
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
        spec = env_spec(env)
        return spec.id if spec is not None else None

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

    def _policy_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of the policy class beyond spaces and schedule (subclasses add their own)."""
        return {"n_objectives": self.n_objectives, **self.policy_kwargs}

    def _setup_model(self) -> None:
        if self.dataset is None and self.n_objectives is None:
            raise ValueError(
                f"{type(self).__name__} needs a dataset (or an env with a vector reward_space) to know its spaces"
            )
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.policy = self.policy_class(
            self.observation_space, self.action_space, self.lr_schedule, **self._policy_kwargs()
        )
        self.policy = self.policy.to(self.device)
        self._create_aliases()
        # A silent logger until learn() configures the user's, so that train() can be called on its own.
        self._logger = Logger(folder=None, output_formats=[])
        if self.dataset is not None:
            observations = self.dataset.observations
            self.policy.set_observation_statistics(observations.mean(axis=0), observations.std(axis=0))
            self._build_buffer()

    def _create_aliases(self) -> None:
        """Expose the policy's networks as attributes (SB3's convention); subclasses list theirs."""

    def _build_buffer(self) -> None:
        assert self.dataset is not None
        self.replay_buffer = self.buffer_class(
            self.dataset,
            obs_mean=self.policy.obs_mean.cpu().numpy(),
            obs_std=self.policy.obs_std.cpu().numpy(),
            device=self.device,
            theta=self.theta,
            use_dataset_preferences=self.use_dataset_preferences,
            seed=self.seed,
            n_steps=self.n_steps,
            gamma=self.gamma,
            **self._buffer_kwargs(),
        )

    def _buffer_kwargs(self) -> dict[str, Any]:
        """Keyword arguments of the buffer beyond data, statistics, device, theta and seed (subclasses add theirs)."""
        return {}

    def set_dataset(self, dataset: MODataset | str | os.PathLike) -> None:
        """
        Give the model (new) training data, keeping its networks and its state statistics.

        :param dataset: an :class:`~sb3_prmorl.data.MODataset` or a path to a dataset file
        """
        self.dataset = self._check_dataset(self._as_dataset(dataset))
        self.env_id = self.env_id or self.dataset.env_id
        self._build_buffer()

    # --- training -----------------------------------------------------------------------------------------

    def _update_learning_rate(self, optimizers: th.optim.Optimizer | list[th.optim.Optimizer]) -> None:
        # A decay over gradient steps rather than SB3's progress through one learn call, so that splitting
        # training into several calls changes nothing.
        if self.lr_decay_steps is None:
            super()._update_learning_rate(optimizers)
            return
        assert isinstance(self.learning_rate, (int, float))
        rate = cosine_decay(float(self.learning_rate), self._n_updates, self.lr_decay_steps)
        self.logger.record("train/learning_rate", rate)
        for optimizer in optimizers if isinstance(optimizers, list) else [optimizers]:
            utils.update_learning_rate(optimizer, rate)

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
        self: SelfOfflineMOAlgorithm,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1000,
        tb_log_name: str = "run",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> SelfOfflineMOAlgorithm:
        """
        Train for ``total_timesteps`` gradient steps on the dataset.

        :param total_timesteps: number of gradient (critic) steps
        :param callback: SB3 callback(s), called once per gradient step
        :param log_interval: gradient steps between two dumps of the logger, plus one at the end (0: never)
        :param tb_log_name: name of the tensorboard run
        :param reset_num_timesteps: start counting from 0 (and restart the learning-rate schedule)
        :param progress_bar: show a progress bar (tqdm and rich)
        """
        if self.replay_buffer is None:
            raise RuntimeError("The model has no dataset to learn from: pass dataset=... or call set_dataset()")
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
        if log_interval > 0 and self.num_timesteps % log_interval != 0:
            self._dump_logs()  # the last steps get their row too, so a budget under log_interval is not left unlogged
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
        self, observations: np.ndarray, preferences: np.ndarray, *, deterministic: bool = True
    ) -> np.ndarray:
        """
        Actions for a batch, without checks: one network call for the whole batch.

        :param observations: raw observations, shape ``(batch, obs_dim)``
        :param preferences: simplex rows, shape ``(batch, n_objectives)``
        :param deterministic: act deterministically (keyword-only, so that a third positional argument meant for a
            model with more inputs is refused rather than taken for this flag)
        :return: actions in the env's bounds, shape ``(batch, act_dim)``
        """
        return self._act_batch(observations, preferences, self._acting_conditions, deterministic)

    def _act_batch(
        self,
        observations: np.ndarray,
        preferences: np.ndarray,
        conditions: Callable[[th.Tensor, th.Tensor], th.Tensor],
        deterministic: bool,
    ) -> np.ndarray:
        """
        The network pass of :meth:`predict_batch`.

        :param observations: raw observations, shape ``(batch, obs_dim)``
        :param preferences: simplex rows, shape ``(batch, n_objectives)``
        :param conditions: builds the policy input from the raw observation and preference tensors
        :param deterministic: act deterministically
        :return: actions in the env's bounds, shape ``(batch, act_dim)``
        """
        self.policy.set_training_mode(False)
        with th.no_grad():
            obs = th.as_tensor(np.asarray(observations, dtype=np.float32), device=self.device)
            prefs = th.as_tensor(np.asarray(preferences, dtype=np.float32), device=self.device)
            policy_input = conditions(obs, prefs)
            with self._autocast():
                actions = self.policy.act(policy_input, prefs, deterministic=deterministic).float().cpu().numpy()
        return self.policy.unscale_action(actions)

    def _acting_conditions(self, observations: th.Tensor, preferences: th.Tensor) -> th.Tensor:
        """The policy input ``[normalised state, w]``; subclasses add or change inputs."""
        return th.cat((self.policy.normalize_observation(observations), preferences), dim=1)

    def _autocast(self) -> th.autocast:
        """bfloat16 autocast of the network passes when :attr:`bf16_enabled` (losses stay in float32)."""
        return th.autocast(self.device.type, dtype=th.bfloat16, enabled=self.bf16_enabled)

    @property
    def bf16_enabled(self) -> bool:
        """Whether the networks run under bfloat16 autocast: ``use_bf16``, or if ``None`` whether bf16 is fast here."""
        return bf16_is_fast(self.device) if self.use_bf16 is None else bool(self.use_bf16)

    def _check_inputs(
        self, observation: np.ndarray, preference: np.ndarray | list[float]
    ) -> tuple[np.ndarray, np.ndarray]:
        """Validate an observation (or batch) and preference(s); return 2-D arrays with one preference per row."""
        obs = np.asarray(observation, dtype=np.float32)
        obs_dim = int(np.prod(self.observation_space.shape))
        if obs.shape[-1:] != (obs_dim,) or obs.ndim not in (1, 2):
            raise ValueError(f"observation must have shape ({obs_dim},) or (batch, {obs_dim}), got {obs.shape}")
        obs = obs.reshape(-1, obs_dim)
        if not np.all(np.isfinite(obs)):
            raise ValueError("observation contains NaN or inf")
        assert self.n_objectives is not None
        prefs = check_preferences(preference, self.n_objectives)
        if len(prefs) == 1:
            prefs = np.repeat(prefs, len(obs), axis=0)
        elif len(prefs) != len(obs):
            raise ValueError(f"got {len(prefs)} preferences for {len(obs)} observations")
        return obs, prefs

    def predict(  # type: ignore[override]
        self,
        observation: np.ndarray,
        preference: np.ndarray | list[float],
        deterministic: bool = True,
    ) -> tuple[np.ndarray, None]:
        """
        Act for a preference.

        :param observation: one observation ``(obs_dim,)`` or a batch ``(batch, obs_dim)``
        :param preference: one preference of length ``n_objectives`` (for every row) or one per row; normalised
            to sum to 1
        :param deterministic: act deterministically
        :return: the action(s), shaped like the observation's batch, and ``None`` (SB3's recurrent-state slot)
        :raises ValueError: on a wrong observation shape or preference length, NaN or negative entries
        """
        obs, prefs = self._check_inputs(observation, preference)
        actions = self.predict_batch(obs, prefs, deterministic=deterministic)
        return (actions[0] if np.ndim(observation) == 1 else actions), None

    # --- saving -------------------------------------------------------------------------------------------

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "dataset"]

    @classmethod
    def load(  # type: ignore[override]
        cls: type[SelfOfflineMOAlgorithm],
        path: str | pathlib.Path | io.BufferedIOBase,
        env: GymEnv | None = None,
        device: th.device | str = "auto",
        dataset: MODataset | str | os.PathLike | None = None,
        custom_objects: dict[str, Any] | None = None,
        print_system_info: bool = False,
        force_reset: bool = True,
        allow_pickle: bool = False,
        **kwargs: Any,
    ) -> SelfOfflineMOAlgorithm:
        """
        Load a model saved by :meth:`save`; the dataset is not in the file, so pass ``dataset`` to go on training.

        Nothing in the file is run: the pickled attributes are read with a restricted unpickler that resolves only
        what this project saves (numbers, arrays, spaces, schedules, optimiser classes, this package's classes;
        see :func:`sb3_prmorl.safe_pickle.model_global`) and the tensors with ``torch.load(weights_only=True)``.

        :param path: the zip file (``.zip`` may be left out), or an open binary file
        :param env: an environment to attach (its spaces are checked)
        :param device: where to put the networks
        :param dataset: training data to attach (its spaces are checked; the saved state statistics are kept)
        :param custom_objects: SB3's replacements for saved attributes (these are not read from the file)
        :param print_system_info: print the system info stored in the file
        :param force_reset: SB3's flag, kept for compatibility
        :param allow_pickle: unpickle the saved attributes with SB3's cloudpickle, which runs whatever the file
            names: **unsafe for files you do not trust**; needed only for attributes outside the allow-list (a
            policy class or schedule defined in a script, for example)
        :param kwargs: attributes to change on the loaded model
        :raises FileNotFoundError: when there is no such file
        :raises ValueError: naming the file and the problem when it is not a model of this class, was saved by a
            newer version, is corrupt, or names a global outside the allow-list (then also the entry and the global)
        """
        source, decoded = read_model_file(path, cls.__name__, allow_pickle, replaced=set(custom_objects or {}))
        model = super().load(
            source,
            env=env,
            device=device,
            custom_objects={**decoded, **(custom_objects or {})},
            print_system_info=print_system_info,
            force_reset=force_reset,
            **kwargs,
        )
        model._upgrade_loaded(model.prmorl_format_version)
        model.prmorl_format_version = MODEL_FORMAT_VERSION
        if dataset is not None:
            model.set_dataset(dataset)
        return model

    def _upgrade_loaded(self, format_version: int) -> None:
        """Set what a model file of an older ``format_version`` does not hold (subclasses know their changes)."""
