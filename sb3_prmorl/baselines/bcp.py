"""BC(P): behaviour cloning conditioned on the behaviour preference."""

from __future__ import annotations

import os
from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_prmorl.baselines.policies import BCPolicy
from sb3_prmorl.data.dataset import MODataset
from sb3_prmorl.offline import OfflineMOAlgorithm


class BCP(OfflineMOAlgorithm):
    """
    BC(P): preference-conditioned behaviour cloning, a baseline of PRMORL.

    Paper: Lin, Q., et al. "Policy-regularized Offline Multi-objective Reinforcement Learning", AAMAS 2024,
    Section 5 and Appendix B. A deterministic MLP ``pi(s, w)`` (tanh output) is fitted by squared error to the
    data action, with ``w`` the behaviour preference of the transition's trajectory (the buffer with
    ``theta = 0``): the approximate ``R(tau) / ||R(tau)||_1`` by default, the dataset's stored preferences with
    ``use_dataset_preferences=True`` (the paper's BC(P) has access to them). At deployment it is conditioned on the
    target preference.

    ``learn(total_timesteps)`` counts gradient steps; it never steps an environment.

    :param policy: ``"MlpPolicy"`` or a :class:`~sb3_prmorl.baselines.policies.BCPolicy` subclass
    :param env: optional environment (an instance or a Gymnasium id) with a vector ``reward_space``; it checks the
        dataset's spaces and is the default environment of evaluation
    :param dataset: an :class:`~sb3_prmorl.data.MODataset` or a path to a dataset file; may be given later with
        :meth:`set_dataset`
    :param learning_rate: Adam learning rate, a float or an SB3 schedule
    :param lr_decay_steps: decay a float ``learning_rate`` to 0 along a cosine over this many gradient steps
        (however they are split into ``learn`` calls); ``None`` keeps it constant
    :param batch_size: transitions per gradient step
    :param use_dataset_preferences: condition on the dataset's stored behaviour preferences instead of the
        ``R(tau) / ||R(tau)||_1`` estimate
    :param policy_kwargs: keyword arguments of the policy (``actor_kwargs={"net_arch": ...}``, default 3 x 400)
    :param tensorboard_log: tensorboard log folder
    :param verbose: 0 silent, 1 training logs on stdout
    :param seed: seed of every random generator involved
    :param device: ``"auto"``, ``"cpu"``, ``"cuda"``...
    :param _init_setup_model: build the networks at construction
    """

    policy_aliases: ClassVar[dict[str, type[BCPolicy]]] = {"MlpPolicy": BCPolicy}
    #: No behaviour-cloning weight input (``predict_batch`` takes observations and preferences only).
    takes_bc_weight: ClassVar[bool] = False
    policy: BCPolicy

    def __init__(
        self,
        policy: str | type[BCPolicy] = "MlpPolicy",
        env: GymEnv | str | None = None,
        dataset: MODataset | str | os.PathLike | None = None,
        learning_rate: float | Schedule = 3e-4,
        lr_decay_steps: int | None = None,
        batch_size: int = 256,
        use_dataset_preferences: bool = False,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        super().__init__(
            policy,
            env,
            dataset,
            learning_rate,
            lr_decay_steps=lr_decay_steps,
            batch_size=batch_size,
            theta=0.0,  # the behaviour preference itself: BC(P) imitates each trajectory at its own preference
            use_dataset_preferences=use_dataset_preferences,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            seed=seed,
            device=device,
        )
        if _init_setup_model:
            self._setup_model()

    def _create_aliases(self) -> None:
        self.actor = self.policy.actor

    def _training_batch(self, batch_size: int) -> tuple[th.Tensor, th.Tensor]:
        """The actor inputs ``[state, w]`` and target actions of one batch."""
        assert self.replay_buffer is not None
        batch = self.replay_buffer.sample(batch_size)
        return th.cat((batch.observations, batch.preferences), dim=1), batch.actions

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        """
        Run ``gradient_steps`` behaviour-cloning updates.

        :param gradient_steps: number of updates
        :param batch_size: transitions per update
        """
        if self.replay_buffer is None:
            raise RuntimeError(f"{type(self).__name__} has no dataset to train on: pass dataset=... or set_dataset()")
        self.policy.set_training_mode(True)
        self._update_learning_rate([self.actor.optimizer])
        for _ in range(gradient_steps):
            self._n_updates += 1
            conditions, actions = self._training_batch(batch_size)
            loss = self.actor.bc_loss(conditions, actions).mean()
            self.actor.optimizer.zero_grad(set_to_none=True)
            loss.backward()
            self.actor.optimizer.step()
            self.logger.record_mean("train/bc_loss", loss.item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "actor"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "actor.optimizer"], []
