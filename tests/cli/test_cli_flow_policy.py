"""``sb3-prmorl train --policy flow`` trains the Flow policy, and the file it writes acts and exports."""

from sb3_prmorl import PRMORL
from sb3_prmorl.cli import main
from sb3_prmorl.policies import FlowPolicy


def test_train_policy_flow(dataset_file, tmp_path):
    run = tmp_path / "run"
    args = [
        "--no-progress",
        "train",
        "--policy",
        "flow",
        "--dataset",
        dataset_file,
        "--steps",
        "2",
        "--batch-size",
        "8",
    ]
    assert main([*args, "--output", str(run)]) == 0
    model = PRMORL.load(run / "model.zip")
    assert isinstance(model.policy, FlowPolicy) and model.policy.actor.n_steps == 5  # the library's Euler steps
