"""ParetoFrontCallback evaluates every eval_freq steps, logs the metrics and keeps (and saves) the best front."""

import numpy as np
from stable_baselines3.common.logger import KVWriter, Logger

from sb3_prmorl.callbacks import ParetoFrontCallback
from sb3_prmorl.evaluation import ParetoFrontResult
from sb3_prmorl.toy import TOY_ENV_ID, ScriptedModel


class MemoryWriter(KVWriter):
    def __init__(self) -> None:
        self.rows: list[tuple[int, dict]] = []

    def write(self, key_values, key_excluded, step=0) -> None:
        self.rows.append((step, dict(key_values)))


class TrainingModel(ScriptedModel):
    """A ScriptedModel with the attributes an SB3 callback touches; ``spread`` widens its front."""

    def __init__(self) -> None:
        super().__init__()
        self.writer = MemoryWriter()
        self.logger = Logger(folder=None, output_formats=[self.writer])
        self.num_timesteps = 0
        self.spread = 1.0
        self.saved: list[str] = []

    def action(self, preferences, bc_weights):
        return self.spread * super().action(preferences, bc_weights)

    def save(self, path) -> None:
        self.saved.append(str(path))
        with open(path, "w") as handle:
            handle.write(f"spread={self.spread}")


def test_evaluates_logs_and_keeps_best(tmp_path):
    model = TrainingModel()
    callback = ParetoFrontCallback(
        TOY_ENV_ID,
        eval_freq=3,
        preferences=np.array([[0.0, 1.0], [0.5, 0.5], [1.0, 0.0]]),
        n_episodes=2,
        bc_weight=0.2,
        best_model_save_path=tmp_path,
        log_path=tmp_path / "logs",
        verbose=0,
    )
    callback.init_callback(model)
    for step, spread in zip(range(1, 10), [0.3125] * 3 + [0.0625] * 3 + [0.625] * 3, strict=True):
        model.num_timesteps = step
        model.spread = spread
        assert callback.on_step()

    assert [step for step, _ in callback.history] == [3, 6, 9]
    logged = {step: row for step, row in model.writer.rows}
    assert sorted(logged) == [3, 6, 9]
    for step, result in callback.history:
        assert logged[step]["eval/hypervolume"] == result.hypervolume
        assert logged[step]["eval/sparsity"] == result.sparsity
        assert logged[step]["eval/expected_utility"] == result.expected_utility
    hvs = [result.hypervolume for _, result in callback.history]
    assert hvs[1] < hvs[0] < hvs[2]
    assert callback.best_result is callback.history[2][1]
    # Saved at the first evaluation and again when it improved, never for the worse one.
    assert len(model.saved) == 2
    assert (tmp_path / "best_model.zip").read_text() == "spread=0.625"
    assert ParetoFrontResult.from_json(tmp_path / "logs" / "pareto_front_6.json").hypervolume == hvs[1]
