"""MO-HalfCheetah-v2 terminates once the pitch reaches 50 degrees, and not before."""

import gymnasium
import numpy as np

import sb3_prmorl.envs  # noqa: F401  (registers the ids)


def _step_from_pitch(pitch_deg: float) -> bool:
    env = gymnasium.make("MO-HalfCheetah-v2")
    env.reset(seed=0)
    base = env.unwrapped
    qpos, qvel = base.data.qpos.copy(), np.zeros(base.model.nv)
    qpos[2] = np.deg2rad(pitch_deg)
    base.set_state(qpos, qvel)
    # Zero action and zero velocity: the pitch barely moves in one step.
    _, _, terminated, truncated, _ = env.step(np.zeros(6, dtype=np.float32))
    assert not truncated
    return terminated


def test_terminates_beyond_50_degrees() -> None:
    assert _step_from_pitch(55.0)
    assert _step_from_pitch(-55.0)


def test_keeps_going_below_50_degrees() -> None:
    assert not _step_from_pitch(30.0)
    assert not _step_from_pitch(-30.0)


def test_truncates_at_500_steps() -> None:
    env = gymnasium.make("MO-HalfCheetah-v2")
    assert env.spec.max_episode_steps == 500
    env.reset(seed=0)
    ends = []
    for _ in range(500):
        _, _, terminated, truncated, _ = env.step(np.zeros(6, dtype=np.float32))
        ends.append((terminated, truncated))
    # Standing still never tips the cheetah over: only the time limit ends the episode, at step 500 exactly.
    assert ends[:-1] == [(False, False)] * 499
    assert ends[-1] == (False, True)
