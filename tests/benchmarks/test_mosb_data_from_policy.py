"""A registry MOSB medium set that is not cached is rolled out from its committed SAC policy."""

from __future__ import annotations

import core
import pytest

from sb3_prmorl.data.mosb import SACRecipe, collect_mosb_datasets

TINY_SAC = {"learning_starts": 50, "batch_size": 16, "policy_kwargs": {"net_arch": [16, 16]}}


def test_missing_medium_file_is_rolled_out_from_the_committed_policy(tmp_path, monkeypatch):
    run = tmp_path / "run"
    paths = collect_mosb_datasets(
        "MOSB-HalfCheetah-v5", run, ("medium",), SACRecipe(train_timesteps=80, n_steps=40, sac_kwargs=TINY_SAC)
    )
    monkeypatch.setattr(core, "BEHAVIOUR_POLICIES", run)
    cache = tmp_path / "cache"
    dataset = core.DATASETS["mosb-halfcheetah-medium"].load(cache)
    assert (cache / "MOSB-HalfCheetah-v5_medium.hdf5").is_file() and dataset.n_transitions == 40
    assert dataset.fingerprint() == core.load_d4rl(paths["medium"]).fingerprint()
    # medium-replay is the training run's own buffer: no policy makes it again.
    with pytest.raises(SystemExit, match="make_mosb_datasets.py --env MOSB-HalfCheetah-v5 --kinds medium-replay"):
        core.DATASETS["mosb-halfcheetah-medium-replay"].load(cache)
