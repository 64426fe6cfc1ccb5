"""Importing sb3_prmorl.envs registers the ids; make_env is quiet and names unknown ids."""

import gymnasium
import pytest

import sb3_prmorl.envs
from sb3_prmorl.envs import MO_ENV_SPECS, make_env, objective_names, register_envs


def test_ids_registered_on_import() -> None:
    env = gymnasium.make("MO-HalfCheetah-v2")
    assert env.spec.id == "MO-HalfCheetah-v2"
    assert isinstance(env.unwrapped, sb3_prmorl.envs.MOHalfCheetahEnv)
    for env_id, spec in MO_ENV_SPECS.items():
        assert gymnasium.spec(env_id).max_episode_steps == spec.max_episode_steps


def test_register_is_idempotent() -> None:
    register_envs()
    register_envs()
    assert gymnasium.spec("MO-Swimmer-v2").entry_point == MO_ENV_SPECS["MO-Swimmer-v2"].entry_point


def test_make_env_unknown_id() -> None:
    with pytest.raises(ValueError, match="unknown env id 'MO-Nothing-v0'"):
        make_env("MO-Nothing-v0")


def test_make_env_silences_settotalmass_only(capfd: pytest.CaptureFixture[str]) -> None:
    for _ in range(3):
        make_env("MO-HalfCheetah-v2")
    assert "settotalmass" not in capfd.readouterr().err
    # Outside env creation, MuJoCo's stderr is untouched.
    gymnasium.make("HalfCheetah-v5")
    assert "settotalmass" in capfd.readouterr().err


def test_objective_names_are_the_envs_own_without_building_it() -> None:
    for env_id in MO_ENV_SPECS:
        env = make_env(env_id)
        assert objective_names(env_id) == tuple(env.unwrapped.objective_names)
        assert len(objective_names(env_id)) == env.unwrapped.reward_space.shape[0]
    assert objective_names("MOSB-HalfCheetah-v5") == ("run", "energy")
    assert objective_names("CartPole-v1") is None
