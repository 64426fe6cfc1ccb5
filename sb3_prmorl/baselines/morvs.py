"""MORvS(P) (PEDA): RvS conditioned on the preference and on the future return per objective per step left."""

from __future__ import annotations

import os
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_prmorl.baselines.bcp import BCP
from sb3_prmorl.baselines.policies import MORvSPolicy
from sb3_prmorl.buffers import OfflineMOBuffer
from sb3_prmorl.data.dataset import MODataset


def per_step_returns_to_go(dataset: MODataset) -> np.ndarray:
    """
    Each transition's undiscounted future return, per objective, divided by the steps left in its trajectory
    (the current one included): RvS's "average reward-to-go".

    :param dataset: the offline data
    :return: shape ``(n_transitions, n_objectives)``, float64
    """
    rewards = dataset.rewards.astype(np.float64)
    # A reverse cumulative sum over the whole table, cut at each trajectory's end.
    suffix = np.concatenate((np.cumsum(rewards[::-1], axis=0)[::-1], np.zeros((1, rewards.shape[1]))))
    ends = (dataset.trajectory_starts + dataset.trajectory_lengths)[dataset.trajectory_ids()]
    returns_to_go = suffix[:-1] - suffix[ends]
    steps_left = ends - np.arange(dataset.n_transitions)
    return returns_to_go / steps_left[:, None]


class ReturnToGoBuffer(OfflineMOBuffer):
    """
    The offline buffer plus each transition's future return per step left (:func:`per_step_returns_to_go`).
    The arguments are those of :class:`~sb3_prmorl.buffers.OfflineMOBuffer`.
    """

    def __init__(self, dataset: MODataset, *args: Any, **kwargs: Any) -> None:
        super().__init__(dataset, *args, **kwargs)
        self.per_step_returns = th.as_tensor(per_step_returns_to_go(dataset), dtype=th.float32, device=self.device)
        #: The per-step return of each whole trajectory (its first transition's), shape ``(n_trajectories, n)``.
        self.trajectory_per_step_returns = self.per_step_returns[
            th.as_tensor(dataset.trajectory_starts, device=self.device)
        ]


class MORvS(BCP):
    """
    MORvS(P), the RvS variant of PEDA, a baseline of PRMORL.

    Papers: Zhu, B., Dang, M., Grover, A. "Scaling Pareto-Efficient Decision Making via Offline Multi-Objective
    RL", ICLR 2023 (PEDA); used as a baseline in Lin, Q., et al. "Policy-regularized Offline Multi-objective
    Reinforcement Learning", AAMAS 2024, Appendix B. An MLP ``pi(s, w, g)`` is fitted by squared error to the
    data action, with ``w`` the behaviour preference of the transition's trajectory (as in :class:`BCP`) and
    ``g`` the future return of each objective divided by the steps left in the trajectory, z-scored with the
    dataset's statistics. The network is RvS's: 2 x 1024 ReLU; the learning rate RvS's 1e-3.

    Deployment target. PEDA fits, per objective, a linear regression from the behaviour preference to the
    trajectory return, starts an episode at ``g = R_target(w) / horizon`` and after each step subtracts the
    reward just received from the remaining target. Here the regression is fitted to each trajectory's return
    *per step* (its length varies where episodes terminate), on this dataset's trajectories (PEDA loads a
    regression fitted once on the expert-uniform data), and ``predict`` conditions on the constant
    ``g = target_return_scale * g_target(w)`` at every step: **a deviation**, because the rollout protocol gives
    the policy observations only, no rewards, so the target cannot be updated from feedback. When rewards track
    the target the two coincide. ``target_return_scale > 1`` asks for more than the data's average (for
    objectives that are positive). PEDA's multi-objective variant feeds ``w * g`` (elementwise); with ``w`` an
    input as well, the plain ``g`` carries the same information.

    :param policy: ``"MlpPolicy"`` or a :class:`~sb3_prmorl.baselines.policies.MORvSPolicy` subclass
    :param env: optional environment with a vector ``reward_space``; it checks the dataset's spaces and is the
        default environment of evaluation
    :param dataset: an :class:`~sb3_prmorl.data.MODataset` or a path to a dataset file; may be given later with
        :meth:`set_dataset` (the return statistics and target model stay those of the first dataset)
    :param learning_rate: Adam learning rate, a float or an SB3 schedule
    :param lr_decay_steps: decay a float ``learning_rate`` to 0 along a cosine over this many gradient steps
        (however they are split into ``learn`` calls); ``None`` keeps it constant
    :param batch_size: transitions per gradient step
    :param target_return_scale: factor on the per-step return target at deployment (PEDA's ``rtg_scale``)
    :param use_dataset_preferences: condition on the dataset's stored behaviour preferences instead of the
        ``R(tau) / ||R(tau)||_1`` estimate (PEDA uses the stored ones)
    :param policy_kwargs: keyword arguments of the policy (``actor_kwargs={"net_arch": ...}``)
    :param tensorboard_log: tensorboard log folder
    :param verbose: 0 silent, 1 training logs on stdout
    :param seed: seed of every random generator involved
    :param device: ``"auto"``, ``"cpu"``, ``"cuda"``...
    :param _init_setup_model: build the networks at construction
    """

    policy_aliases: ClassVar[dict[str, type[MORvSPolicy]]] = {"MlpPolicy": MORvSPolicy}  # type: ignore[assignment]
    policy: MORvSPolicy
    buffer_class = ReturnToGoBuffer
    replay_buffer: ReturnToGoBuffer | None  # type: ignore[assignment]

    def __init__(
        self,
        policy: str | type[MORvSPolicy] = "MlpPolicy",
        env: GymEnv | str | None = None,
        dataset: MODataset | str | os.PathLike | None = None,
        learning_rate: float | Schedule = 1e-3,
        lr_decay_steps: int | None = None,
        batch_size: int = 256,
        target_return_scale: float = 1.0,
        use_dataset_preferences: bool = False,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        self.target_return_scale = float(target_return_scale)
        super().__init__(
            policy,
            env,
            dataset,
            learning_rate,
            lr_decay_steps=lr_decay_steps,
            batch_size=batch_size,
            use_dataset_preferences=use_dataset_preferences,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=_init_setup_model,
        )

    def _setup_model(self) -> None:
        super()._setup_model()
        if self.replay_buffer is not None:
            returns = self.replay_buffer.per_step_returns
            self.policy.set_return_statistics(returns.mean(dim=0).cpu().numpy(), returns.std(dim=0).cpu().numpy())
            self.policy.set_target_coefficients(self.fit_target_coefficients(self.replay_buffer))

    @staticmethod
    def fit_target_coefficients(buffer: ReturnToGoBuffer) -> np.ndarray:
        """
        PEDA's target model: per objective, the least-squares linear map from a trajectory's behaviour preference
        to its per-step return. No intercept is needed: preferences sum to 1, so ``w @ C`` is already affine.

        :param buffer: the buffer over the training data
        :return: coefficients ``C``, shape ``(n_objectives, n_objectives)``
        """
        preferences = buffer.trajectory_preferences.cpu().double().numpy()
        returns = buffer.trajectory_per_step_returns.cpu().double().numpy()
        return np.linalg.lstsq(preferences, returns, rcond=None)[0]

    def per_step_targets(self, preferences: np.ndarray) -> np.ndarray:
        """
        The per-step return ``g`` that :meth:`predict` conditions on for each preference.

        :param preferences: simplex rows, shape ``(batch, n_objectives)``
        :return: shape ``(batch, n_objectives)``
        """
        with th.no_grad():
            prefs = th.as_tensor(np.asarray(preferences, dtype=np.float32), device=self.device)
            return (self.target_return_scale * self.policy.target_returns(prefs)).cpu().numpy()

    def _training_batch(self, batch_size: int) -> tuple[th.Tensor, th.Tensor]:
        assert self.replay_buffer is not None
        indices = self.replay_buffer.sample_indices(batch_size)
        batch = self.replay_buffer.gather(indices)
        returns = self.replay_buffer.per_step_returns[indices]
        return self.policy.conditions(batch.observations, batch.preferences, returns), batch.actions

    def _acting_conditions(self, observations: th.Tensor, preferences: th.Tensor) -> th.Tensor:
        targets = self.target_return_scale * self.policy.target_returns(preferences)
        return self.policy.conditions(self.policy.normalize_observation(observations), preferences, targets)
