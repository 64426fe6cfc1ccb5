"""
Check ``MO-Hopper-3obj-v5`` against mo-gymnasium's ``mo-hopper-v5``: the same resets, the same random actions,
and every vector reward, observation and termination compared.

mo-gymnasium is no dependency of the library; install it anywhere on the path (its package ``__init__`` needs
pygame, so this script loads only its Hopper module from the installed files)::

    pip install --target /tmp/mo_gym --no-deps mo-gymnasium
    PYTHONPATH=/tmp/mo_gym python benchmarks/check_envs_vs_mo_gymnasium.py
"""

from __future__ import annotations

import argparse
import importlib.metadata
import importlib.util
import json
from pathlib import Path

import numpy as np
from core import RESULTS, provenance

from sb3_prmorl._io import write_text_atomic
from sb3_prmorl.envs import make_env


def mo_gymnasium_hopper() -> type:
    """mo-gymnasium's ``MOHopperEnv`` (v5), loaded from its file without importing the whole package."""
    package = importlib.util.find_spec("mo_gymnasium")
    if package is None or package.submodule_search_locations is None:
        raise SystemExit("mo-gymnasium is not installed: pip install --target DIR --no-deps mo-gymnasium")
    path = Path(next(iter(package.submodule_search_locations))) / "envs" / "mujoco" / "hopper_v5.py"
    spec = importlib.util.spec_from_file_location("mo_gymnasium_hopper_v5", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.MOHopperEnv


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--out", type=Path, default=RESULTS / "reference_checks" / "check_envs_vs_mo_gymnasium.json")
    args = parser.parse_args()
    theirs_class = mo_gymnasium_hopper()
    ours, theirs = make_env("MO-Hopper-3obj-v5"), theirs_class()
    rng = np.random.default_rng(0)
    worst = {"reward": 0.0, "observation": 0.0}
    steps = terminations = mismatched_terminations = 0
    for episode in range(args.episodes):
        obs_ours, _ = ours.reset(seed=episode)
        obs_theirs, _ = theirs.reset(seed=episode)
        worst["observation"] = max(worst["observation"], float(np.abs(obs_ours - obs_theirs).max()))
        for _ in range(1000):
            # Within the bounds: beyond them mo-gymnasium squares the unclipped action (see MOHopper3ObjEnv).
            action = rng.uniform(-1.0, 1.0, size=3)
            obs_ours, reward_ours, term_ours, trunc_ours, _ = ours.step(action)
            obs_theirs, reward_theirs, term_theirs, _, _ = theirs.step(action)
            steps += 1
            worst["reward"] = max(worst["reward"], float(np.abs(reward_ours - reward_theirs).max()))
            worst["observation"] = max(worst["observation"], float(np.abs(obs_ours - obs_theirs).max()))
            mismatched_terminations += int(term_ours != term_theirs)
            if term_ours or trunc_ours:
                terminations += int(term_ours)
                break
    result = {
        **provenance(),
        "env": "MO-Hopper-3obj-v5",
        "reference": f"mo-gymnasium {importlib.metadata.version('mo-gymnasium')} MOHopperEnv (mo-hopper-v5)",
        "episodes": args.episodes,
        "steps": steps,
        "terminations": terminations,
        "mismatched_terminations": mismatched_terminations,
        "max_abs_reward_difference": worst["reward"],
        "max_abs_observation_difference": worst["observation"],
    }
    write_text_atomic(args.out, json.dumps(result, indent=1))
    print(json.dumps({key: result[key] for key in list(result)[5:]}, indent=1))


if __name__ == "__main__":
    main()
