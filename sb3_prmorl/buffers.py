"""The offline vector-reward buffer: a whole dataset as tensors on the model's device, sampled with preferences."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import torch as th

from sb3_prmorl.data.dataset import MODataset
from sb3_prmorl.preferences import sample_near_preferences


class PreferenceBatch(NamedTuple):
    """One training batch; every field is a tensor with ``batch`` rows."""

    observations: th.Tensor  #: normalised states
    actions: th.Tensor  #: data actions, scaled to [-1, 1]
    next_observations: th.Tensor  #: normalised states to bootstrap from (``n_steps`` ahead, or the last one)
    rewards: th.Tensor  #: raw vector rewards (their discounted sum over ``n_steps``), ``(batch, n_objectives)``
    dones: th.Tensor  #: 1.0 where those steps end in a true terminal (no bootstrapping), ``(batch, 1)``
    discounts: th.Tensor  #: the discount of the bootstrapped value, ``gamma ** steps``, ``(batch, 1)``
    preferences: th.Tensor  #: target preferences w drawn from P(w | tau), ``(batch, n_objectives)``
    bc_weights: th.Tensor  #: w_bc drawn from U(w_bc_min, 1), ``(batch, 1)``
    #: the data's action at the bootstrap state, scaled to [-1, 1] (a buffer built with ``next_actions=True``)
    next_actions: th.Tensor | None = None
    #: 1.0 where the data hold that action (the trajectory goes on past the bootstrap state), ``(batch, 1)``
    next_action_mask: th.Tensor | None = None
    #: the data's discounted vector return from each state on (a buffer built with ``returns_to_go=True``)
    returns_to_go: th.Tensor | None = None


def check_n_steps(n_steps: float) -> int:
    """``n_steps`` as an int, or a ``ValueError`` naming it unless it is a positive integer."""
    if int(n_steps) != n_steps or n_steps < 1:
        raise ValueError(f"n_steps must be a positive integer, got {n_steps!r}")
    return int(n_steps)


def n_step_transitions(
    dataset: MODataset, n_steps: int, gamma: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """
    Each transition's ``n_steps``-step critic target along its own trajectory: from transition ``t``, the
    ``m = min(n_steps, steps left in its trajectory)`` rewards ``sum_k gamma^k r_{t+k}``, the state after them,
    whether they end in a true terminal (a fall, not a time limit), and the discount ``gamma^m`` of the value
    bootstrapped there. The later steps follow the data's actions, uncorrected, as SB3's ``NStepReplayBuffer``
    does: the target mixes the behaviour's returns into the policy's, and propagates values ``n_steps`` times
    faster per backup.

    :param dataset: the offline data
    :param n_steps: the look-ahead, >= 1 (1: the one-step transitions themselves)
    :param gamma: the discount factor
    :return: rewards ``(N, n_objectives)``, next observations ``(N, obs_dim)``, terminals ``(N,)`` and
        discounts ``(N,)``
    """
    n_steps = check_n_steps(n_steps)
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
    steps, left = _steps_left(dataset)
    taken = np.minimum(n_steps, left)
    rewards = np.zeros(dataset.rewards.shape, dtype=np.float64)
    for k in range(n_steps):
        within = (k < taken)[:, None]
        rewards += np.where(within, gamma**k * dataset.rewards[np.minimum(steps + k, len(steps) - 1)], 0.0)
    last = steps + taken - 1
    return rewards, dataset.next_observations[last], np.asarray(dataset.terminals)[last], gamma**taken


def next_data_actions(dataset: MODataset, n_steps: int) -> tuple[np.ndarray, np.ndarray]:
    """
    The data's action at each transition's bootstrap state (``n_steps`` ahead, as :func:`n_step_transitions`
    takes them), for a critic penalty on the target action's distance to it (ReBRAC). The last transition of a
    trajectory has none: its bootstrap state ends the trajectory (a fall, or a time limit the data stop at).

    :param dataset: the offline data
    :param n_steps: the look-ahead, >= 1
    :return: the actions ``(N, act_dim)`` (those without one repeat the transition's own, masked out) and
        whether each exists ``(N,)``
    """
    n_steps = check_n_steps(n_steps)
    steps, left = _steps_left(dataset)
    exists = n_steps < left
    return dataset.actions[np.where(exists, steps + n_steps, steps)], exists


def discounted_returns_to_go(dataset: MODataset, gamma: float) -> np.ndarray:
    """
    Each transition's discounted vector return along its own trajectory, ``G_t = sum_k gamma^k r_{t+k}``: the
    value of the data's own behaviour, which the critic's values approach as training goes on. Where a trajectory
    stops at a time limit rather than a fall, the steps beyond it are taken at that trajectory's mean reward,
    ``gamma^m mean(r) / (1 - gamma)`` (none with ``gamma = 1``), as a critic that bootstraps through the
    truncation would value them.

    :param dataset: the offline data
    :param gamma: the discount factor, in [0, 1]
    :return: shape ``(n_transitions, n_objectives)``, float64
    """
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must lie in [0, 1], got {gamma}")
    rewards = dataset.rewards.astype(np.float64)
    lengths = np.asarray(dataset.trajectory_lengths)
    ends = dataset.trajectory_starts + lengths
    truncated = ~np.asarray(dataset.terminals, dtype=bool)[ends - 1]
    tail = np.zeros((len(lengths), dataset.n_objectives))
    if gamma < 1.0:
        mean_rewards = dataset.trajectory_returns() / lengths[:, None]
        tail[truncated] = mean_rewards[truncated] / (1.0 - gamma)
    returns = np.zeros_like(rewards)
    # Backwards from every trajectory's end at once: step k sets the k-th last transition of each long enough one.
    following = tail
    for k in range(int(lengths.max(initial=0))):
        alive = lengths > k
        positions = ends[alive] - 1 - k
        returns[positions] = rewards[positions] + gamma * following[alive]
        following = np.zeros_like(tail)
        following[alive] = returns[positions]
    return returns


def _steps_left(dataset: MODataset) -> tuple[np.ndarray, np.ndarray]:
    """Each transition's index and the steps from it to its trajectory's end, itself included."""
    lengths = np.asarray(dataset.trajectory_lengths)
    ids = dataset.trajectory_ids()
    steps = np.arange(dataset.n_transitions)
    return steps, dataset.trajectory_starts[ids] + lengths[ids] - steps


class OfflineMOBuffer:
    """
    The dataset's transitions, normalised once and held on the device, with each transition's trajectory
    preference, sampled "trajectory first": a transition of trajectory tau gets a target preference from
    ``P(w | tau)`` (PrefID filtering with threshold ``theta``) and a behaviour-cloning weight from
    ``U(bc_weight_min, 1)``. A whole batch is drawn at once.

    :param dataset: the offline data
    :param obs_mean: state mean used for normalisation
    :param obs_std: state scale used for normalisation (already including its epsilon)
    :param device: where the tensors live
    :param theta: PrefID threshold (0: exactly the behaviour preference; >= 0.5: the whole simplex)
    :param bc_weight_min: lower bound of the behaviour-cloning weight
    :param use_dataset_preferences: take the behaviour preferences stored in the dataset instead of the
        ``R(tau) / ||R(tau)||_1`` estimate (the paper's setting assumes they are unknown)
    :param seed: seed of the buffer's own random generator
    :param n_steps: the transitions' critic targets look this many steps ahead along their trajectory
        (:func:`n_step_transitions`); 1 is the one-step target
    :param gamma: the discount of those steps
    :param next_actions: also hold the data's action at each bootstrap state (:func:`next_data_actions`), which
        batches then carry
    :param returns_to_go: also hold each transition's discounted return (:func:`discounted_returns_to_go`, at
        ``gamma``), which batches then carry
    """

    def __init__(
        self,
        dataset: MODataset,
        obs_mean: np.ndarray,
        obs_std: np.ndarray,
        device: th.device | str = "cpu",
        theta: float = 0.0,
        bc_weight_min: float = 0.2,
        use_dataset_preferences: bool = False,
        seed: int | None = None,
        n_steps: int = 1,
        gamma: float = 0.99,
        next_actions: bool = False,
        returns_to_go: bool = False,
    ) -> None:
        if not 0.0 <= bc_weight_min <= 1.0:
            raise ValueError(f"bc_weight_min must lie in [0, 1], got {bc_weight_min}")
        if theta < 0:
            raise ValueError(f"theta must be >= 0, got {theta}")
        self.device = th.device(device)
        self.theta = theta
        self.bc_weight_min = bc_weight_min
        self.n_objectives = dataset.n_objectives
        self.size = dataset.n_transitions

        if use_dataset_preferences:
            if dataset.behaviour_preferences is None:
                raise ValueError("use_dataset_preferences=True but the dataset stores no behaviour preferences")
            trajectory_preferences = np.asarray(dataset.behaviour_preferences, dtype=np.float64)
            trajectory_preferences = trajectory_preferences / trajectory_preferences.sum(axis=1, keepdims=True)
        else:
            trajectory_preferences = dataset.estimated_preferences()
        low, high = dataset.action_low, dataset.action_high

        def tensor(array: np.ndarray) -> th.Tensor:
            return th.as_tensor(np.ascontiguousarray(array, dtype=np.float32), device=self.device)

        def scaled(actions: np.ndarray) -> th.Tensor:
            return tensor(2.0 * (actions - low) / (high - low) - 1.0)

        rewards, next_observations, terminals, discounts = n_step_transitions(dataset, n_steps, gamma)
        self.n_steps = n_steps
        self.observations = tensor((dataset.observations - obs_mean) / obs_std)
        self.next_observations = tensor((next_observations - obs_mean) / obs_std)
        self.actions = scaled(dataset.actions)
        self.rewards = tensor(rewards)
        self.dones = tensor(terminals.reshape(-1, 1))
        self.discounts = tensor(discounts.reshape(-1, 1))
        self.next_actions: th.Tensor | None = None
        self.next_action_mask: th.Tensor | None = None
        if next_actions:
            actions, exists = next_data_actions(dataset, n_steps)
            self.next_actions = scaled(actions)
            self.next_action_mask = tensor(exists.reshape(-1, 1))
        self.returns_to_go = tensor(discounted_returns_to_go(dataset, gamma)) if returns_to_go else None
        self.trajectory_ids = th.as_tensor(dataset.trajectory_ids(), device=self.device)
        self.trajectory_preferences = tensor(trajectory_preferences)
        self.generator = th.Generator(device=self.device)
        self.generator.manual_seed(int(np.random.SeedSequence(seed).generate_state(1)[0]))

    def sample(self, batch_size: int) -> PreferenceBatch:
        """
        Draw ``batch_size`` transitions uniformly, with a target preference and a w_bc for each.

        :param batch_size: number of transitions
        """
        return self.gather(self.sample_indices(batch_size))

    def sample_indices(self, batch_size: int) -> th.Tensor:
        """
        ``batch_size`` transition indices drawn uniformly (with replacement), for :meth:`gather`.

        :param batch_size: number of transitions
        """
        return th.randint(0, self.size, (batch_size,), device=self.device, generator=self.generator)

    def gather(self, indices: th.Tensor) -> PreferenceBatch:
        """
        The batch of the given transitions, with a fresh target preference and w_bc for each.

        :param indices: transition indices, shape ``(batch,)``
        """
        batch_size = len(indices)
        anchors = self.trajectory_preferences[self.trajectory_ids[indices]]
        preferences = sample_near_preferences(anchors, self.theta, generator=self.generator)
        bc_weights = th.empty(batch_size, 1, device=self.device).uniform_(
            self.bc_weight_min, 1.0, generator=self.generator
        )
        return PreferenceBatch(
            observations=self.observations[indices],
            actions=self.actions[indices],
            next_observations=self.next_observations[indices],
            rewards=self.rewards[indices],
            dones=self.dones[indices],
            discounts=self.discounts[indices],
            preferences=preferences,
            bc_weights=bc_weights,
            next_actions=None if self.next_actions is None else self.next_actions[indices],
            next_action_mask=None if self.next_action_mask is None else self.next_action_mask[indices],
            returns_to_go=None if self.returns_to_go is None else self.returns_to_go[indices],
        )
