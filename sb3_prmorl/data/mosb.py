"""MOSB-style single-preference datasets: a SAC agent trained on the scalar reward, recorded in the D4RL layout.

D4RL's MuJoCo datasets come from one SAC agent per env: ``medium`` is a partly trained policy's rollouts,
``medium-replay`` is the replay buffer that agent filled until it reached medium performance, and
``medium-expert`` is medium rollouts concatenated with an expert's. :func:`collect_mosb` (one kind) and
:func:`collect_mosb_datasets` (several kinds from one agent), given a seeded :class:`SACRecipe`, repeat this with
Stable-Baselines3's SAC on a ``MOSB-*-v5`` env (trained on ``info["scalar_reward"]``, the v5 env's own
reward) and writes ``observations``, ``actions``, the scalar ``rewards``, ``terminals``, ``timeouts``,
``infos/qpos``, ``infos/qvel``, ``next_observations`` and ``infos/next_qpos``, so that
:func:`sb3_prmorl.data.d4rl.load_d4rl` turns the file into the two-objective dataset. ``infos/objectives``
also stores the env's own vector reward, which the converter's recomputation must equal.
"""

from __future__ import annotations

import json
import os
import time
from collections import defaultdict
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Literal

import gymnasium as gym
import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback

from sb3_prmorl.data.behaviour_policy import (
    as_json_argument,
    behaviour_policy_sha256,
    load_behaviour_policy,
    save_behaviour_policy,
)
from sb3_prmorl.data.d4rl import save_d4rl
from sb3_prmorl.data.sac_run_state import capture_run_state, load_run_state, restore_run_state, save_run_state
from sb3_prmorl.envs import make_env
from sb3_prmorl.version import __version__

__all__ = [
    "MOSB_KINDS",
    "SACRecipe",
    "ScalarRewardRecorder",
    "StopAtReturn",
    "collect_mosb",
    "collect_mosb_datasets",
    "rollout_mosb",
]

#: The dataset kinds :func:`collect_mosb` makes.
MOSB_KINDS = ("medium", "medium-replay", "medium-expert")


class ScalarRewardRecorder(gym.Wrapper):
    """
    Gives the agent the scalar reward ``info["scalar_reward"]`` of a vector-reward MuJoCo env and records every
    transition with its simulator state, for a D4RL-layout file.

    :param env: a vector-reward MuJoCo env (a ``MOSB-*`` id made by :func:`sb3_prmorl.envs.make_env`)
    """

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        self.rows: dict[str, list[np.ndarray]] = defaultdict(list)
        #: whether ``step`` records (set False to step without keeping transitions)
        self.recording = True
        self._observation: np.ndarray | None = None

    def reset(self, **kwargs: Any) -> tuple[np.ndarray, dict[str, Any]]:
        """Reset the env and remember the first observation."""
        observation, info = self.env.reset(**kwargs)
        self._observation = observation
        return observation, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Step the env, record the transition, and return the scalar reward."""
        data = self.env.unwrapped.data
        qpos, qvel = data.qpos.copy(), data.qvel.copy()
        space = self.env.action_space
        action = np.clip(np.asarray(action, dtype=np.float32), space.low, space.high)
        observation, objectives, terminated, truncated, info = self.env.step(action)
        if not self.recording:
            self._observation = observation
            return observation, float(info["scalar_reward"]), terminated, truncated, info
        for key, value in (
            ("observations", self._observation),
            ("actions", action),
            ("rewards", info["scalar_reward"]),
            ("objectives", objectives),
            ("terminals", terminated),
            ("timeouts", truncated and not terminated),
            ("qpos", qpos),
            ("qvel", qvel),
            ("next_observations", observation),
            ("next_qpos", self.env.unwrapped.data.qpos.copy()),
        ):
            self.rows[key].append(np.asarray(value))
        self._observation = observation
        return observation, float(info["scalar_reward"]), terminated, truncated, info

    def take(self, first: int = 0) -> dict[str, np.ndarray]:
        """
        The transitions recorded from index ``first`` on, as arrays; a last unfinished episode ends in a timeout
        (the collection cut it).

        :param first: the first transition to return
        """
        arrays = {key: np.stack(values[first:]) for key, values in self.rows.items()}
        if len(arrays["terminals"]) and not (arrays["terminals"][-1] or arrays["timeouts"][-1]):
            arrays["timeouts"][-1] = True
        return arrays


class StopAtReturn(BaseCallback):
    """
    Stops an SB3 agent trained on a :class:`ScalarRewardRecorder` env at the first evaluation whose mean scalar
    return reaches ``target``: D4RL's "medium" policies were stopped at about a third of an expert's return.

    :param env: a fresh env of the same id, for the evaluations
    :param target: the mean scalar return to stop at
    :param every: agent steps between evaluations
    :param seed: seeds the evaluation episodes
    :param n_episodes: episodes of the stochastic policy per evaluation (the data are collected stochastically)
    """

    def __init__(self, env: gym.Env, target: float, every: int, seed: int, n_episodes: int = 2) -> None:
        super().__init__()
        self.env = ScalarRewardRecorder(env)
        self.env.recording = False
        self.target, self.every, self.seed, self.n_episodes = target, every, seed, n_episodes
        #: each evaluation's agent steps and mean return
        self.history: list[dict[str, float]] = []
        #: whether an evaluation reached ``target``
        self.reached = False

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every:
            return True
        returns = []
        for episode in range(self.n_episodes):
            observation, _ = self.env.reset(seed=self.seed + self.num_timesteps + episode)
            done, total = False, 0.0
            while not done:
                action, _ = self.model.predict(observation, deterministic=False)
                observation, reward, terminated, truncated, _ = self.env.step(action)
                total, done = total + reward, terminated or truncated
            returns.append(total)
        mean_return = float(np.mean(returns))
        self.history.append({"timesteps": self.num_timesteps, "mean_return": round(mean_return, 2)})
        self.reached = mean_return >= self.target
        return not self.reached


def _rollout(model: Any, env_id: str, n_steps: int, seed: int, env_kwargs: dict[str, Any]) -> dict[str, np.ndarray]:
    """
    ``n_steps`` transitions of the SAC policy (stochastic, as D4RL's were), episode after episode, from env seed
    ``seed``; the action noise comes from torch's global generator as it stands (in a run: as training left it,
    which the saved policy records).
    """
    recorder = ScalarRewardRecorder(make_env(env_id, **env_kwargs))
    observation, _ = recorder.reset(seed=seed)
    for _ in range(n_steps):
        action, _ = model.predict(observation, deterministic=False)
        observation, _, terminated, truncated, _ = recorder.step(action)
        if terminated or truncated:
            observation, _ = recorder.reset()
    recorder.close()
    return recorder.take()


@dataclass(frozen=True)
class SACRecipe:
    """
    The seeded budget of one MOSB collection: everything that decides which data come out, recorded in the file.

    :param train_timesteps: SAC steps to the medium policy; with ``target_return``, the most it may take
    :param n_steps: transitions per rolled-out policy
    :param expert_timesteps: total SAC steps of the expert (``"medium-expert"`` only; ``None``: 5x medium)
    :param seed: seeds SAC, the rollouts and the evaluations
    :param target_return: stop the medium training at the first evaluation whose mean scalar return (2 episodes
        of the stochastic policy, as the data are collected) reaches this, as D4RL stopped at about a third of an
        expert's return (HalfCheetah medium: about 4,800); ``None`` trains ``train_timesteps``
    :param eval_every: SAC steps between those evaluations
    :param sac_kwargs: further arguments of ``stable_baselines3.SAC``
    :param env_kwargs: arguments of the env
    """

    train_timesteps: int = 200_000
    n_steps: int = 1_000_000
    expert_timesteps: int | None = None
    seed: int = 0
    target_return: float | None = None
    eval_every: int = 10_000
    sac_kwargs: dict[str, Any] = field(default_factory=dict)
    env_kwargs: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.train_timesteps < 1 or self.n_steps < 1:
            raise ValueError(f"train_timesteps and n_steps must be >= 1, got {self.train_timesteps}, {self.n_steps}")
        if self.target_return is not None and self.eval_every < 1:
            raise ValueError(f"eval_every must be >= 1, got {self.eval_every}")

    @property
    def expert_budget(self) -> int:
        """Total SAC steps of the expert: ``expert_timesteps``, or five times the medium budget."""
        return self.expert_timesteps if self.expert_timesteps is not None else 5 * self.train_timesteps


def collect_mosb(
    env_id: str,
    kind: Literal["medium", "medium-replay", "medium-expert"],
    path: str | os.PathLike[str],
    recipe: SACRecipe | None = None,
    progress_bar: bool = False,
    checkpoint: str | os.PathLike[str] | None = None,
) -> Path:
    """
    Train SAC on the scalar reward of a ``MOSB-*-v5`` env and write a D4RL-layout file of the chosen kind.

    :param env_id: e.g. ``"MOSB-HalfCheetah-v5"``
    :param kind: ``"medium"`` (``n_steps`` of the SAC policy after ``train_timesteps``), ``"medium-replay"``
        (every transition of those ``train_timesteps``, the replay buffer), or ``"medium-expert"`` (``n_steps``
        of the medium policy followed by ``n_steps`` of the same agent trained on to ``expert_timesteps``)
    :param path: the ``.hdf5`` file to write
    :param recipe: the SAC budget and seeds (``None``: :class:`SACRecipe`'s defaults)
    :param progress_bar: show SAC's progress bar (one bar per ``eval_every`` steps)
    :param checkpoint: a file that keeps the whole run (agent, replay buffer, env, random generators and the
        transitions recorded so far) every ``eval_every`` SAC steps and after the medium rollouts; where it
        exists, the collection resumes from it and writes the same data as a run that never stopped. It is
        refused if made for another env, kinds or recipe, and removed once the data are written.
    :return: the path written; the medium (and, for ``"medium-expert"``, the expert) SAC policy is written beside
        it as ``<stem>_medium_policy.pt`` (``<stem>_expert_policy.pt``), see :func:`rollout_mosb`
    """
    path = Path(path)
    policies = {stage: path.with_name(f"{path.stem}_{stage}_policy.pt") for stage in ("medium", "expert")}
    return _collect(env_id, {kind: path}, recipe or SACRecipe(), progress_bar, checkpoint, policies)[kind]


def collect_mosb_datasets(
    env_id: str,
    folder: str | os.PathLike[str],
    kinds: tuple[str, ...] = MOSB_KINDS,
    recipe: SACRecipe | None = None,
    progress_bar: bool = False,
    checkpoint: str | os.PathLike[str] | None = None,
) -> dict[str, Path]:
    """
    Several kinds from one SAC agent, as D4RL made them: the medium-replay buffer is the one that led to the
    medium policy, and medium-expert reuses the medium rollouts. Files are ``<folder>/<env_id>_<kind>.hdf5``.

    :param env_id: e.g. ``"MOSB-HalfCheetah-v5"``
    :param folder: where to write the files
    :param kinds: any of :data:`MOSB_KINDS`
    :param recipe: see :func:`collect_mosb`
    :param progress_bar: see :func:`collect_mosb`
    :param checkpoint: see :func:`collect_mosb`
    :return: the path written for each kind; the SAC policies go to ``<folder>/<env_id>_medium_policy.pt`` and,
        with ``"medium-expert"``, ``<folder>/<env_id>_expert_policy.pt`` (see :func:`rollout_mosb`)
    """
    paths = {kind: Path(folder) / f"{env_id}_{kind}.hdf5" for kind in kinds}
    policies = {stage: Path(folder) / f"{env_id}_{stage}_policy.pt" for stage in ("medium", "expert")}
    return _collect(env_id, paths, recipe or SACRecipe(), progress_bar, checkpoint, policies)


def rollout_mosb(
    policy: str | os.PathLike[str], path: str | os.PathLike[str], n_steps: int | None = None, seed: int | None = None
) -> Path:
    """
    Make a ``"medium"`` file again from a saved behaviour policy, without training: with the run's own
    ``n_steps`` and seed it holds the same transitions as the file the run wrote (on the same kind of CPU).

    :param policy: a ``<env_id>_medium_policy.pt`` written by :func:`collect_mosb_datasets` or
        :func:`collect_mosb`
    :param path: the ``.hdf5`` file to write
    :param n_steps: transitions to roll out (``None``: the run's ``n_steps``)
    :param seed: seeds the env and the action noise (``None``: the run's env seed, and torch's generator as the
        run's training left it, stored in the file)
    :return: the path written
    """
    model, description = load_behaviour_policy(policy)
    about = description["about"]
    if about.get("stage") != "medium":
        raise ValueError(f"{policy}: a policy of the {about.get('stage')!r} stage; medium data need the medium one")
    n_steps = about["recipe"]["n_steps"] if n_steps is None else n_steps
    if seed is None:
        rollout_seed, torch_rng = about["rollout_seed"], description["rollout_torch_rng"]
    else:
        rollout_seed, torch_rng = seed + 1, torch.Generator().manual_seed(seed + 1).get_state()
    started = time.time()
    # The caller's generator is put back afterwards.
    with torch.random.fork_rng(devices=[]):
        torch.set_rng_state(torch_rng)
        arrays = _rollout(model, description["env_id"], n_steps, rollout_seed, description["env_kwargs"])
    recipe = dict(about["recipe"], n_steps=n_steps, seed=rollout_seed - 1)
    seconds = time.time() - started
    metadata = _metadata(description["env_id"], "medium", about, recipe, description["sha256"], seconds, started)
    return _write(path, description["env_id"], arrays, metadata)


def _fingerprint(env_id: str, kinds: list[str], recipe: SACRecipe) -> dict[str, str]:
    """What decides a collection's data, as strings, to refuse resuming another collection's checkpoint."""
    fields = {name: repr(value) for name, value in sorted(asdict(recipe).items())}
    return {"env_id": env_id, "kinds": repr(sorted(kinds)), **fields}


def _resume(checkpoint: Path, model: Any, fingerprint: dict[str, str]) -> dict[str, Any]:
    state = load_run_state(checkpoint)
    saved = json.loads(state["extra"]["fingerprint"])
    differing = sorted(key for key in fingerprint.keys() | saved.keys() if fingerprint.get(key) != saved.get(key))
    if differing:
        raise ValueError(
            f"{checkpoint}: checkpoint of another collection ("
            + ", ".join(f"{key} {saved.get(key)} there, {fingerprint.get(key)} here" for key in differing)
            + "); remove it or pass the same env, kinds and recipe"
        )
    return restore_run_state(model, state)


def _train(
    model: Any, until: int, every: int, stop: StopAtReturn | None, progress_bar: bool, save: Callable[[], None]
) -> None:
    """
    SAC's ``learn`` in runs that end at the multiples of ``every`` (where ``stop`` evaluates), with the run's
    state saved after each, until ``until`` total steps or until ``stop`` reaches its target.
    """
    while model.num_timesteps < until:
        steps = min(every - model.num_timesteps % every, until - model.num_timesteps)
        model.learn(steps, callback=stop, reset_num_timesteps=False, progress_bar=progress_bar)
        if stop is not None and stop.reached:
            return
        save()


def _collect(
    env_id: str,
    paths: dict[str, Path],
    recipe: SACRecipe,
    progress_bar: bool,
    checkpoint: str | os.PathLike[str] | None,
    policies: dict[str, Path],
) -> dict[str, Path]:
    from stable_baselines3 import SAC

    unknown = [kind for kind in paths if kind not in MOSB_KINDS]
    if unknown or not paths:
        raise ValueError(f"kinds must be among {MOSB_KINDS}, got {list(paths)}")
    env_kwargs, seed, expert_timesteps = recipe.env_kwargs, recipe.seed, recipe.expert_budget
    if "medium-expert" in paths and expert_timesteps <= recipe.train_timesteps:
        raise ValueError(
            f"expert_timesteps ({expert_timesteps}) must exceed train_timesteps ({recipe.train_timesteps})"
        )
    if callable(recipe.sac_kwargs.get("learning_rate")) or recipe.sac_kwargs.get("action_noise") is not None:
        raise ValueError(
            "sac_kwargs: SAC trains in one learn call per eval_every steps, where a learning-rate schedule or "
            "action noise would start again; pass a constant learning_rate and no action_noise"
        )
    as_json_argument(recipe.sac_kwargs.get("policy_kwargs", {}), "sac_kwargs['policy_kwargs']")
    as_json_argument(env_kwargs, "env_kwargs")
    started = time.time()
    training = ScalarRewardRecorder(make_env(env_id, **env_kwargs))
    training.reset(seed=seed)
    model = SAC("MlpPolicy", training, seed=seed, verbose=0, **recipe.sac_kwargs)
    stop = None
    if recipe.target_return is not None:
        stop = StopAtReturn(make_env(env_id, **env_kwargs), recipe.target_return, recipe.eval_every, seed + 3)
    fingerprint = _fingerprint(env_id, list(paths), recipe)
    progress: dict[str, Any] = {"stage": "medium", "seconds": 0.0, "started": started, "medium_timesteps": 0}
    medium: dict[str, np.ndarray] | None = None
    if checkpoint is not None and Path(checkpoint).exists():
        extra = _resume(Path(checkpoint), model, fingerprint)
        progress = json.loads(extra["progress"])
        if stop is not None:
            stop.history = progress["history"]
        if extra["medium"]:
            medium = {key: array.numpy() for key, array in extra["medium"].items()}
    session_started = time.time()

    def seconds() -> float:
        """Collection time over every session so far."""
        return progress["seconds"] + time.time() - session_started

    def save() -> None:
        if checkpoint is None:
            return
        saved = dict(progress, history=stop.history if stop is not None else [], seconds=seconds())
        arrays = {key: torch.from_numpy(value) for key, value in (medium or {}).items()}
        extra = {"fingerprint": json.dumps(fingerprint), "progress": json.dumps(saved), "medium": arrays}
        save_run_state(checkpoint, capture_run_state(model, extra))

    def about(stage: str) -> dict[str, Any]:
        """What a saved policy records of the run that trained it."""
        return {
            "stage": stage,
            "train_timesteps": progress["medium_timesteps"],
            "expert_timesteps": expert_timesteps if stage == "expert" else None,
            "evaluations": stop.history if stop is not None else [],
            "recipe": _recipe_fields(recipe),
            "rollout_seed": seed + 1 if stage == "medium" else seed + 2,
            "library_version": __version__,
        }

    if progress["stage"] == "medium":
        _train(model, recipe.train_timesteps, recipe.eval_every, stop, progress_bar, save)
        progress["medium_timesteps"] = model.num_timesteps
        rollout_rng = torch.get_rng_state()
        save_behaviour_policy(policies["medium"], model, env_id, env_kwargs, about("medium"), rollout_rng)
        if "medium" in paths or "medium-expert" in paths:
            medium = _rollout(model, env_id, recipe.n_steps, seed + 1, env_kwargs)
        progress["stage"] = "expert"
        if "medium-expert" in paths:
            save()
    data: dict[str, dict[str, np.ndarray]] = {}
    if "medium-replay" in paths:
        data["medium-replay"] = training.take()
    if medium is not None:
        data["medium"] = medium
    if "medium-expert" in paths:
        assert medium is not None
        training.recording = False  # the expert's training transitions are not part of the data
        _train(model, expert_timesteps, recipe.eval_every, None, progress_bar, save)
        rollout_rng = torch.get_rng_state()
        save_behaviour_policy(policies["expert"], model, env_id, env_kwargs, about("expert"), rollout_rng)
        expert = _rollout(model, env_id, recipe.n_steps, seed + 2, env_kwargs)
        data["medium-expert"] = {key: np.concatenate((medium[key], expert[key])) for key in expert}
    training.close()
    collection_seconds = seconds()
    medium_sha256 = behaviour_policy_sha256(policies["medium"])
    recipe_fields = _recipe_fields(recipe)
    written = {}
    for kind, path in paths.items():
        metadata = _metadata(
            env_id,
            kind,
            about("medium"),
            recipe_fields,
            medium_sha256,
            collection_seconds,
            progress["started"],
            expert_timesteps if kind == "medium-expert" else None,
        )
        written[kind] = _write(path, env_id, data[kind], metadata)
    if checkpoint is not None:
        Path(checkpoint).unlink(missing_ok=True)
    return written


def _recipe_fields(recipe: SACRecipe) -> dict[str, Any]:
    """The recipe as JSON values (SAC and env arguments as their repr, as the file's metadata keeps them)."""
    fields = asdict(recipe)
    fields["sac_kwargs"] = {key: repr(value) for key, value in recipe.sac_kwargs.items()}
    fields["env_kwargs"] = {key: repr(value) for key, value in recipe.env_kwargs.items()}
    return fields


def _metadata(
    env_id: str,
    kind: str,
    about: dict[str, Any],
    recipe: dict[str, Any],
    policy_sha256: str,
    seconds: float,
    started: float,
    expert_timesteps: int | None = None,
) -> dict[str, Any]:
    """
    A MOSB file's metadata: the behaviour (its medium policy's file hash), its SAC budget and evaluations, and the
    collection.
    """
    return {
        "collector": "sb3_prmorl.data.mosb",
        "env_id": env_id,
        "kind": kind,
        "behaviour": "stable_baselines3.SAC on info['scalar_reward']",
        "train_timesteps": about["train_timesteps"],
        "train_timesteps_cap": recipe["train_timesteps"],
        "target_return": recipe["target_return"],
        "eval_every": recipe["eval_every"],
        "evaluations": about["evaluations"],
        "expert_timesteps": expert_timesteps,
        "n_steps": recipe["n_steps"],
        "seed": recipe["seed"],
        "sac_kwargs": recipe["sac_kwargs"],
        "env_kwargs": recipe["env_kwargs"],
        "collection_seconds": round(seconds, 2),
        "created_utc": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime(started)),
        "library_version": __version__,
        "behaviour_policy_sha256": policy_sha256,
    }


def _write(path: str | os.PathLike[str], env_id: str, arrays: dict[str, np.ndarray], metadata: dict[str, Any]) -> Path:
    return save_d4rl(
        path,
        observations=arrays["observations"],
        actions=arrays["actions"],
        rewards=arrays["rewards"],
        terminals=arrays["terminals"],
        timeouts=arrays["timeouts"],
        qpos=arrays["qpos"],
        qvel=arrays["qvel"],
        next_observations=arrays["next_observations"],
        next_qpos=arrays["next_qpos"],
        env_id=env_id,
        metadata=metadata,
        extra={"infos/objectives": arrays["objectives"]},
    )
