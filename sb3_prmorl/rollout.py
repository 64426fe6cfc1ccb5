"""
Batched episodes: many seeded episodes of one env, stepped together, with one policy call per time step.

Evaluation (101 preferences x 5 episodes) and weight adaptation run hundreds of short episodes at once.
:func:`run_episodes` resets one env per seed, asks the policy for the actions of every running episode in
one call, and lets finished episodes drop out. Two backends step the envs:

- ``"gymnasium"``: a Python loop over Gymnasium envs; works for any registered vector-reward env.
- ``"mujoco"``: MuJoCo's own batched stepping (``mujoco.rollout.Rollout``, several threads) for the
  :class:`~sb3_prmorl.envs.MOMujocoMixin` envs whose step depends on ``qpos`` / ``qvel`` only (every
  ``MO-*`` / ``MOSB-*`` id but ``MO-Ant-v2``). Each env is still reset through Gymnasium (its seeded initial
  state); observations, objectives and termination are then computed from the returned physics states by
  the env's own batched functions, so the results equal the ``"gymnasium"`` backend's bit for bit.

``"auto"`` takes ``"mujoco"`` where it applies. Envs are kept in a cache between calls (creating a MuJoCo
env takes milliseconds; see :func:`clear_env_cache`): a :class:`BatchedMOEnv` borrows them and gives them back
on :meth:`~BatchedMOEnv.close`, so two batches never share an env, and each is reset with its seed before use.

On top of it, :func:`rollout_preferences` runs a preference-conditioned model (a :class:`PreferencePolicy`) with
one preference and ``w_bc`` per episode, reset with the seeds of :func:`episode_seeds`: the engine that
evaluation (:mod:`sb3_prmorl.evaluation`) and weight adaptation (:mod:`sb3_prmorl.adaptation`) share.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import gymnasium
import mujoco
import mujoco.rollout
import numpy as np
import torch as th
from tqdm.auto import tqdm

from sb3_prmorl.bc_weights import takes_bc_weights
from sb3_prmorl.envs import MOMujocoMixin, env_spec, make_env

#: The accepted values of ``backend``.
BACKENDS = ("auto", "gymnasium", "mujoco")

#: Threads of MuJoCo's batched stepping.
DEFAULT_NTHREAD = 2

#: Seed streams, so that evaluation, weight adaptation and the acting-range choice never reuse each other's seeds.
EVALUATION_STREAM = 0
ADAPTATION_STREAM = 1
ACTING_RANGE_STREAM = 2
#: The most episodes stepped together by default: each MuJoCo env holds about 1 MB, and the rollout engine keeps
#: its envs between calls, so the oracle's 101 x 20 x 5 episodes go in several batches.
MAX_BATCH_EPISODES = 2048


class PreferencePolicy(Protocol):
    """
    What evaluation and adaptation need from a model: the attributes below and a batched, unchecked predict.
    A model whose class says ``takes_bc_weight = True`` (PRMORL) takes ``bc_weights`` (one per row) after
    ``preferences`` as well; a class that does not say takes none.
    """

    n_objectives: int
    env_id: str | None

    def predict_batch(
        self, observations: np.ndarray, preferences: np.ndarray, *, deterministic: bool = True
    ) -> np.ndarray: ...


Policy = Callable[[np.ndarray, np.ndarray], np.ndarray]

_FULLPHYSICS = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
_CTRL = int(mujoco.mjtState.mjSTATE_CTRL)

# Idle envs by configuration; a BatchedMOEnv takes what it needs and puts them back when closed.
_ENV_CACHE: dict[tuple[str, int | None, str], list[gymnasium.Env]] = {}


@dataclass
class EpisodeBatch:
    """
    The outcome of :func:`run_episodes`, one row per seed.

    :param returns: undiscounted vector returns, shape ``(n_episodes, n_objectives)``, float64
    :param lengths: episode lengths, shape ``(n_episodes,)``, int64
    :param trajectories: with ``record=True``, one dict per episode with ``observations``, ``actions``
        (clipped to the action bounds), ``rewards`` ``(T, n_objectives)``, ``next_observations``,
        ``terminals`` (true terminal states only) and ``timeouts`` (time-limit ends); else ``None``
    """

    returns: np.ndarray
    lengths: np.ndarray
    trajectories: list[dict[str, np.ndarray]] | None = None


def clear_env_cache() -> None:
    """Close and forget the idle envs kept between calls of :func:`run_episodes`."""
    for envs in _ENV_CACHE.values():
        for env in envs:
            env.close()
    _ENV_CACHE.clear()


def _cache_key(env_id: str, max_steps: int | None, env_kwargs: dict[str, Any]) -> tuple[str, int | None, str]:
    return env_id, max_steps, repr(sorted(env_kwargs.items()))


def _borrow_envs(env_id: str, n_envs: int, max_steps: int | None, env_kwargs: dict[str, Any]) -> list[gymnasium.Env]:
    """``n_envs`` envs of one configuration: idle ones from the cache first, new ones for the rest."""
    idle = _ENV_CACHE.setdefault(_cache_key(env_id, max_steps, env_kwargs), [])
    envs = [idle.pop() for _ in range(min(n_envs, len(idle)))]
    make_kwargs = dict(env_kwargs) if max_steps is None else {**env_kwargs, "max_episode_steps": max_steps}
    while len(envs) < n_envs:
        envs.append(make_env(env_id, **make_kwargs))
    return envs


def _batched_physics_problem(env: gymnasium.Env) -> str | None:
    """Why the ``"mujoco"`` backend cannot step this env, or ``None`` when it can."""
    base = env.unwrapped
    if not isinstance(base, MOMujocoMixin):
        return f"{type(base).__name__} is not an sb3_prmorl MuJoCo env"
    if not base.state_only:
        return f"{type(base).__name__}'s objectives depend on more than qpos and qvel"
    if base.solver_warmstart:
        return "it was made with solver_warmstart=True (the warm start is not part of the batched state)"
    return None


class BatchedMOEnv:
    """
    A set of envs of one id, reset with one seed each and stepped together; episodes may end at different
    times, and :meth:`step` then moves only the envs named in ``indices``.

    :param env_id: a Gymnasium id with vector rewards
    :param n_envs: number of envs
    :param max_steps: the time limit; ``None`` takes the env spec's ``max_episode_steps``
    :param env_kwargs: keyword arguments of the env
    :param backend: ``"gymnasium"``, ``"mujoco"`` or ``"auto"`` (see :mod:`sb3_prmorl.rollout`)
    :param nthread: threads of MuJoCo's batched stepping (``"mujoco"`` backend)
    """

    def __init__(
        self,
        env_id: str,
        n_envs: int,
        max_steps: int | None = None,
        env_kwargs: dict[str, Any] | None = None,
        backend: str = "auto",
        nthread: int = DEFAULT_NTHREAD,
    ) -> None:
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        if n_envs < 1:
            raise ValueError(f"n_envs must be >= 1, got {n_envs}")
        if max_steps is not None and max_steps < 1:
            raise ValueError(f"max_steps must be >= 1, got {max_steps}")
        if nthread < 0:
            raise ValueError(f"nthread must be >= 0, got {nthread}")
        self.env_id = env_id
        self._cache_key = _cache_key(env_id, max_steps, dict(env_kwargs or {}))
        self._n_envs = int(n_envs)
        self.envs = _borrow_envs(env_id, n_envs, max_steps, dict(env_kwargs or {}))
        try:
            self._configure(max_steps, backend, nthread)
        except BaseException:
            _ENV_CACHE.setdefault(self._cache_key, []).extend(self.envs)
            raise

    def _configure(self, max_steps: int | None, backend: str, nthread: int) -> None:
        env_id, first = self.env_id, self.envs[0]
        limit = max_steps if max_steps is not None else (first.spec.max_episode_steps if first.spec else None)
        if limit is None:
            raise ValueError(f"{env_id} has no time limit (max_episode_steps); pass max_steps")
        self.max_steps = int(limit)
        if not isinstance(first.action_space, gymnasium.spaces.Box) or len(first.action_space.shape) != 1:
            raise ValueError(f"{env_id} must have a 1-D Box action space, got {first.action_space}")
        if first.observation_space.shape is None or len(first.observation_space.shape) != 1:
            raise ValueError(f"{env_id} must have a 1-D observation space, got {first.observation_space}")
        self.obs_dim = int(first.observation_space.shape[0])
        self.act_dim = int(first.action_space.shape[0])
        self.action_low = first.action_space.low.astype(np.float32)
        self.action_high = first.action_space.high.astype(np.float32)

        problem = _batched_physics_problem(first)
        if backend == "mujoco" and problem is not None:
            raise ValueError(f"backend 'mujoco' cannot step {env_id}: {problem}; use backend='gymnasium'")
        self.backend = "mujoco" if backend == "mujoco" or (backend == "auto" and problem is None) else "gymnasium"
        self.nthread = int(nthread)
        self._steps = np.zeros(self.n_envs, dtype=np.int64)
        if self.backend == "mujoco":
            self._init_physics()

    @property
    def n_envs(self) -> int:
        """Number of envs."""
        return self._n_envs

    # --- reset and step -----------------------------------------------------------------------------------

    def reset(self, seeds: Sequence[int] | np.ndarray) -> np.ndarray:
        """
        Reset every env with its own seed.

        :param seeds: one seed per env
        :return: first observations, shape ``(n_envs, obs_dim)``, float32
        """
        seeds = np.asarray(seeds).reshape(-1)
        if len(seeds) != self.n_envs:
            raise ValueError(f"need one seed per env ({self.n_envs}), got {len(seeds)}")
        observations = np.empty((self.n_envs, self.obs_dim), dtype=np.float32)
        for i, (env, seed) in enumerate(zip(self.envs, seeds, strict=True)):
            observations[i], _ = env.reset(seed=int(seed))
        self._steps[:] = 0
        if self.backend == "mujoco":
            for i, env in enumerate(self.envs):
                mujoco.mj_getState(env.unwrapped.model, env.unwrapped.data, self._state[i], _FULLPHYSICS)
        return observations

    def clip_actions(self, actions: np.ndarray, n_rows: int) -> np.ndarray:
        """
        Check a policy's actions and clip them to the action bounds.

        :param actions: shape ``(n_rows, act_dim)``
        :param n_rows: the expected number of rows
        :return: float32 array of shape ``(n_rows, act_dim)``
        """
        actions = np.asarray(actions, dtype=np.float32)
        if actions.shape != (n_rows, self.act_dim):
            raise ValueError(
                f"the policy must return actions of shape ({n_rows}, {self.act_dim}) for {n_rows} observations, "
                f"got {actions.shape}"
            )
        if not np.all(np.isfinite(actions)):
            raise ValueError(
                f"the policy returned NaN or inf actions (rows {np.flatnonzero(~np.isfinite(actions).all(1))})"
            )
        return np.clip(actions, self.action_low, self.action_high)

    def step(
        self, actions: np.ndarray, indices: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """
        Step the envs ``indices`` (default: all) with one action each (clipped to the action bounds).

        :param actions: shape ``(len(indices), act_dim)``
        :param indices: which envs, shape ``(m,)``
        :return: next observations ``(m, obs_dim)`` float32, rewards ``(m, n_objectives)`` float32,
            terminated ``(m,)`` and truncated ``(m,)`` (the time limit reached, as Gymnasium's ``TimeLimit``)
        """
        indices = np.arange(self.n_envs) if indices is None else np.asarray(indices, dtype=np.int64).reshape(-1)
        actions = self.clip_actions(actions, len(indices))
        if self.backend == "mujoco":
            return self._step_physics(actions, indices)
        return self._step_gymnasium(actions, indices)

    def _step_gymnasium(
        self, actions: np.ndarray, indices: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        observations = np.empty((len(indices), self.obs_dim), dtype=np.float32)
        rewards: list[np.ndarray] = []
        terminated = np.empty(len(indices), dtype=bool)
        truncated = np.empty(len(indices), dtype=bool)
        for row, (i, action) in enumerate(zip(indices, actions, strict=True)):
            observations[row], reward, terminated[row], truncated[row], _ = self.envs[i].step(action)
            rewards.append(np.asarray(reward, dtype=np.float32).reshape(-1))
        self._steps[indices] += 1
        return observations, np.stack(rewards), terminated, truncated

    # --- the "mujoco" backend -----------------------------------------------------------------------------

    def _init_physics(self) -> None:
        base = self.envs[0].unwrapped
        model = base.model
        self._frame_skip = int(base.frame_skip)
        self._models = [env.unwrapped.model for env in self.envs]
        # One mjData per thread: mujoco.rollout copies each env's state in before stepping it.
        self._datas = [mujoco.MjData(model) for _ in range(max(1, self.nthread))]
        n_state = mujoco.mj_stateSize(model, _FULLPHYSICS)
        # The mjSTATE_FULLPHYSICS layout: time, then qpos, then qvel, then the rest.
        qpos_start = mujoco.mj_stateSize(model, int(mujoco.mjtState.mjSTATE_TIME))
        self._qpos = slice(qpos_start, qpos_start + model.nq)
        self._qvel = slice(qpos_start + model.nq, qpos_start + model.nq + model.nv)
        self._n_ctrl = mujoco.mj_stateSize(model, _CTRL)
        self._state = np.zeros((self.n_envs, n_state), dtype=np.float64)
        self._rollout = mujoco.rollout.Rollout(nthread=self.nthread)

    def _step_physics(
        self, actions: np.ndarray, indices: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        base: MOMujocoMixin = self.envs[0].unwrapped  # every env has the same configuration
        n = len(indices)
        # The env holds one action for frame_skip physics steps, as MujocoEnv.do_simulation does.
        control = np.ascontiguousarray(
            np.broadcast_to(actions.astype(np.float64)[:, None, :], (n, self._frame_skip, self._n_ctrl))
        )
        initial = np.ascontiguousarray(self._state[indices])
        states = np.empty((n, self._frame_skip, self._state.shape[1]), dtype=np.float64)
        every_env = n == self.n_envs and np.array_equal(indices, np.arange(n))
        models = self._models if every_env else [self._models[i] for i in indices]
        self._rollout.rollout(
            models,
            self._datas,
            initial,
            control,
            control_spec=_CTRL,
            skip_checks=True,
            nstep=self._frame_skip,
            state=states,
        )
        final = states[:, -1]
        self._state[indices] = final
        qpos, qvel = final[:, self._qpos], final[:, self._qvel]
        # The same arithmetic as the v5 envs' x_velocity, so the objectives match bit for bit.
        x_velocity = (qpos[:, 0] - initial[:, self._qpos][:, 0]) / base.dt
        rewards = base.batch_objectives(x_velocity, qpos, actions, qvel=qvel)
        terminated = base.batch_terminated(qpos, qvel)
        observations = base.batch_observations(qpos, qvel).astype(np.float32)
        self._steps[indices] += 1
        truncated = self._steps[indices] >= self.max_steps
        return observations, rewards, terminated, truncated

    def close(self) -> None:
        """Stop the physics threads and give the envs back to the cache (see :func:`clear_env_cache`)."""
        if self.backend == "mujoco" and self._rollout.rollout_ is not None:
            self._rollout.close()
        _ENV_CACHE.setdefault(self._cache_key, []).extend(self.envs)
        self.envs = []


def run_episodes(
    env_id: str,
    policy: Policy,
    seeds: Sequence[int] | np.ndarray,
    max_steps: int | None = None,
    record: bool = False,
    env_kwargs: dict[str, Any] | None = None,
    backend: str = "auto",
    progress_bar: bool = False,
    nthread: int = DEFAULT_NTHREAD,
) -> EpisodeBatch:
    """
    Run one episode per seed, all together.

    At every time step ``policy(obs, idx)`` is called once for all running episodes: ``obs`` float32
    ``(m, obs_dim)`` and ``idx`` int64 ``(m,)``, the positions in ``seeds`` of those rows; it returns
    actions ``(m, act_dim)``, which are clipped to the action bounds. Episodes that terminate or reach the
    time limit drop out.

    :param env_id: a Gymnasium id with vector rewards (e.g. ``"MO-HalfCheetah-v2"``)
    :param policy: the batched policy
    :param seeds: one reset seed per episode
    :param max_steps: the time limit; ``None`` takes the env spec's ``max_episode_steps``
    :param record: also return every episode's transitions
    :param env_kwargs: keyword arguments of the env
    :param backend: ``"gymnasium"``, ``"mujoco"`` or ``"auto"`` (see :mod:`sb3_prmorl.rollout`)
    :param progress_bar: show a progress bar over time steps
    :param nthread: threads of MuJoCo's batched stepping (``"mujoco"`` backend)
    :return: returns, lengths and (with ``record``) trajectories, in the order of ``seeds``
    """
    seeds = np.asarray(seeds)
    if seeds.ndim != 1 or len(seeds) == 0 or not np.issubdtype(seeds.dtype, np.integer):
        raise ValueError(f"seeds must be a non-empty 1-D sequence of integers, got {seeds!r}")
    batch = BatchedMOEnv(env_id, len(seeds), max_steps, env_kwargs, backend, nthread)
    try:
        return _run(batch, policy, seeds, record, progress_bar)
    finally:
        batch.close()


def _run(batch: BatchedMOEnv, policy: Policy, seeds: np.ndarray, record: bool, progress_bar: bool) -> EpisodeBatch:
    """The episode loop of :func:`run_episodes`."""
    env_id = batch.env_id
    n, horizon = len(seeds), batch.max_steps
    observations = batch.reset(seeds)
    lengths = np.zeros(n, dtype=np.int64)
    returns: np.ndarray | None = None
    if record:
        # Row i, step t; observation t + 1 is also the next observation of step t.
        obs_buffer = np.zeros((n, horizon + 1, batch.obs_dim), dtype=np.float32)
        obs_buffer[:, 0] = observations
        action_buffer = np.zeros((n, horizon, batch.act_dim), dtype=np.float32)
        terminal_buffer = np.zeros((n, horizon), dtype=bool)
        timeout_buffer = np.zeros((n, horizon), dtype=bool)
        reward_buffer: np.ndarray | None = None

    running = np.arange(n, dtype=np.int64)
    with tqdm(total=horizon, disable=not progress_bar, desc=f"{env_id} x {n}") as bar:
        for t in range(horizon):
            actions = batch.clip_actions(policy(observations[running], running.copy()), len(running))
            next_obs, rewards, terminated, truncated = batch.step(actions, running)
            if returns is None:
                returns = np.zeros((n, rewards.shape[1]), dtype=np.float64)
            returns[running] += rewards
            lengths[running] += 1
            observations[running] = next_obs
            # Gymnasium may report both; an episode that terminated is not a time-limit end.
            truncated = truncated & ~terminated
            if record:
                if reward_buffer is None:
                    reward_buffer = np.zeros((n, horizon, rewards.shape[1]), dtype=np.float32)
                obs_buffer[running, t + 1] = next_obs
                action_buffer[running, t] = actions
                reward_buffer[running, t] = rewards
                terminal_buffer[running, t] = terminated
                timeout_buffer[running, t] = truncated
            running = running[~(terminated | truncated)]
            bar.update(1)
            if len(running) == 0:
                break
    assert returns is not None  # at least one step was taken
    trajectories = None
    if record:
        assert reward_buffer is not None
        trajectories = [
            {
                "observations": obs_buffer[i, :length].copy(),
                "actions": action_buffer[i, :length].copy(),
                "rewards": reward_buffer[i, :length].copy(),
                "next_observations": obs_buffer[i, 1 : length + 1].copy(),
                "terminals": terminal_buffer[i, :length].copy(),
                "timeouts": timeout_buffer[i, :length].copy(),
            }
            for i, length in enumerate(lengths)
        ]
    return EpisodeBatch(returns=returns, lengths=lengths, trajectories=trajectories)


def _made_kwargs(spec: Any) -> dict[str, Any]:
    """The keyword arguments ``gymnasium.make`` was given beyond the id's registered ones."""
    try:
        registered = gymnasium.spec(spec.id)
    except gymnasium.error.Error:
        return dict(spec.kwargs)
    missing = object()
    made = {}
    for key, value in spec.kwargs.items():
        default = registered.kwargs.get(key, missing)
        try:
            same = default is not missing and bool(default == value)
        except (TypeError, ValueError):  # arrays and other values without one truth value
            same = False
        if not same:
            made[key] = value
    if spec.max_episode_steps != registered.max_episode_steps:
        made["max_episode_steps"] = spec.max_episode_steps
    return made


def resolve_env(env: str | gymnasium.Env | Any | None, model: Any = None) -> tuple[str, dict[str, Any]]:
    """
    The Gymnasium id to roll out in, and the keyword arguments that make the same env again: the string itself;
    ``env.spec.id`` for a Gymnasium env, with the arguments ``gymnasium.make`` got beyond the id's registered
    ones (``gymnasium.make("MO-Hopper-3obj-v5", max_episode_steps=500)`` is re-made with its 500 steps;
    wrappers added after ``make`` are not); the first sub-env's spec for an SB3 ``VecEnv``; or, when ``env`` is
    ``None``, ``model.env_id``, with the arguments of the env the model was built with where it has that id.

    :param env: an env id, a Gymnasium env, an SB3 ``VecEnv`` or ``None``
    :param model: the model, whose ``env_id`` (and env) serve when ``env`` is ``None``
    :return: the env id and its keyword arguments
    :raises ValueError: when no registered id can be found
    """
    if env is None:
        env_id = getattr(model, "env_id", None)
        if not env_id:
            raise ValueError("no env given and the model has no env_id; pass an env id or a Gymnasium env")
        spec = env_spec(getattr(model, "env", None))
        return str(env_id), _made_kwargs(spec) if spec is not None and spec.id == env_id else {}
    if isinstance(env, str):
        return env, {}
    spec = env_spec(env)
    if spec is None or not getattr(spec, "id", None):
        raise ValueError(
            f"cannot find a registered Gymnasium id for {type(env).__name__}: create it with gymnasium.make "
            "or pass the env id as a string"
        )
    return str(spec.id), _made_kwargs(spec)


def episode_seeds(seed: int, n_rows: int, n_episodes: int, stream: int = EVALUATION_STREAM) -> np.ndarray:
    """
    Reset seeds derived from ``(seed, stream, row, episode)`` alone, so a preference's episodes do not change
    when the preference grid or the number of episodes around it does.

    :param seed: the base seed (>= 0)
    :param n_rows: number of rows (preferences, or preference x weight candidates)
    :param n_episodes: episodes per row
    :param stream: separates users of the same base seed (evaluation, adaptation iteration ...)
    :return: ``uint32`` seeds as int64, shape ``(n_rows, n_episodes)``
    """
    if seed < 0 or stream < 0:
        raise ValueError(f"seed and stream must be >= 0, got seed={seed}, stream={stream}")
    seeds = np.empty((n_rows, n_episodes), dtype=np.int64)
    for row in range(n_rows):
        for episode in range(n_episodes):
            seeds[row, episode] = np.random.SeedSequence((seed, stream, row, episode)).generate_state(1)[0]
    return seeds


def _conditioned_policy(
    model: PreferencePolicy, preferences: np.ndarray, bc_weights: np.ndarray, deterministic: bool
) -> Any:
    """
    The batched policy of :func:`run_episodes`: episode ``i`` acts with ``preferences[i]`` and, for a model with a
    ``w_bc`` input, ``bc_weights[i]``.
    """
    if not takes_bc_weights(model):

        def policy(observations: np.ndarray, idx: np.ndarray) -> np.ndarray:
            return model.predict_batch(observations, preferences[idx], deterministic=deterministic)

        return policy

    def weighted_policy(observations: np.ndarray, idx: np.ndarray) -> np.ndarray:
        return model.predict_batch(observations, preferences[idx], bc_weights[idx], deterministic=deterministic)

    return weighted_policy


def rollout_preferences(
    model: PreferencePolicy,
    env_id: str,
    preferences: np.ndarray,
    bc_weights: np.ndarray,
    seeds: np.ndarray,
    deterministic: bool = True,
    max_steps: int | None = None,
    env_kwargs: dict[str, Any] | None = None,
    backend: str = "auto",
    progress_bar: bool = False,
    max_batch_episodes: int | None = MAX_BATCH_EPISODES,
) -> EpisodeBatch:
    """
    One episode per row, each acting with its own preference and behaviour-cloning weight, all rows in one
    batched rollout with one ``model.predict_batch`` call per time step (or in consecutive batches of at most
    ``max_batch_episodes`` rows, which bounds the memory of the envs).

    :param model: the preference-conditioned model
    :param env_id: the Gymnasium id
    :param preferences: one preference per episode, shape ``(M, n_objectives)``
    :param bc_weights: one ``w_bc`` per episode, shape ``(M,)`` (given only to a model with a ``w_bc`` input)
    :param seeds: one reset seed per episode, shape ``(M,)``
    :param deterministic: act deterministically
    :param max_steps: cut episodes after this many steps (``None``: the env's own limit)
    :param env_kwargs: keyword arguments for the env
    :param backend: the rollout backend (see :func:`sb3_prmorl.rollout.run_episodes`)
    :param progress_bar: show a progress bar over time steps
    :param max_batch_episodes: the most episodes stepped together; ``None``: all of them
    :return: the episodes' undiscounted vector returns (``(M, n_objectives)``, float64) and lengths
    """
    preferences = np.ascontiguousarray(preferences, dtype=np.float32)
    bc_weights = np.ascontiguousarray(np.asarray(bc_weights, dtype=np.float32).reshape(-1))
    seeds = np.asarray(seeds, dtype=np.int64).reshape(-1)
    if not (len(preferences) == len(bc_weights) == len(seeds)):
        raise ValueError(
            f"need one preference, bc weight and seed per episode, got {len(preferences)}, "
            f"{len(bc_weights)} and {len(seeds)}"
        )
    if len(seeds) == 0:
        raise ValueError("no episodes to run: need at least one preference")
    if max_batch_episodes is not None and max_batch_episodes < 1:
        raise ValueError(f"max_batch_episodes must be >= 1 or None, got {max_batch_episodes}")
    chunk = len(seeds) if max_batch_episodes is None else max_batch_episodes
    returns, lengths = [], []
    # The policy's own randomness (the Diffusion policy's candidate noise) comes from torch's generator, seeded
    # here from the reset seeds: the rollout is reproducible, and the caller's generator is left as it was.
    device = th.device(getattr(model, "device", "cpu"))
    with th.random.fork_rng(devices=[device.index or 0] if device.type == "cuda" else []):
        th.manual_seed(int(np.random.SeedSequence(seeds.tolist()).generate_state(1)[0]))
        for start in range(0, len(seeds), chunk):
            rows = slice(start, start + chunk)
            batch = run_episodes(
                env_id,
                _conditioned_policy(model, preferences[rows], bc_weights[rows], deterministic),
                seeds[rows].tolist(),
                max_steps=max_steps,
                env_kwargs=env_kwargs,
                backend=backend,
                progress_bar=progress_bar,
            )
            returns.append(np.asarray(batch.returns, dtype=np.float64))
            lengths.append(np.asarray(batch.lengths))
    result = EpisodeBatch(returns=np.concatenate(returns), lengths=np.concatenate(lengths), trajectories=None)
    if result.returns.shape != (len(seeds), model.n_objectives):
        raise ValueError(
            f"{env_id} gave returns of shape {result.returns.shape}, but the model has {model.n_objectives} "
            f"objectives and {len(seeds)} episodes were run"
        )
    return result
