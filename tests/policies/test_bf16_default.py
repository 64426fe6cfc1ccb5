"""use_bf16=None (the default of PRMORL and MO-CQL) follows the hardware; False and True are kept as given, also
through save/load; MO-CQL files from before format 3 (float32 only) load as float32."""

import pytest
import torch as th

import sb3_prmorl.precision as precision
from sb3_prmorl import PRMORL
from sb3_prmorl.baselines import MOCQL
from sb3_prmorl.toy import BASELINE_SETTINGS, small_policy_kwargs, tradeoff_dataset
from tests._hostile_files import edit_model_data


@pytest.fixture
def cpu_bf16(monkeypatch):
    """Set what the CPU probes report; the cached answer is cleared before and after."""

    def set_support(amx: bool, avx512_bf16: bool) -> None:
        monkeypatch.setattr(th.cpu, "_is_amx_tile_supported", lambda: amx, raising=False)
        monkeypatch.setattr(th.cpu, "_is_avx512_bf16_supported", lambda: avx512_bf16, raising=False)
        precision._fast_bf16.cache_clear()

    yield set_support
    precision._fast_bf16.cache_clear()


@pytest.mark.parametrize(
    ("amx", "avx512_bf16", "fast"), [(True, False, True), (False, True, True), (False, False, False)]
)
def test_cpu_probes(cpu_bf16, amx, avx512_bf16, fast):
    cpu_bf16(amx, avx512_bf16)
    assert precision.bf16_is_fast("cpu") is fast
    assert precision.bf16_is_fast(th.device("meta")) is False


def autocast_on(model: PRMORL | MOCQL) -> bool:
    with model._autocast():
        return th.is_autocast_enabled("cpu")


def small_model(cls: type[PRMORL | MOCQL], **kwargs) -> PRMORL | MOCQL:
    if cls is MOCQL:
        return MOCQL(dataset=tradeoff_dataset(50), device="cpu", **{**BASELINE_SETTINGS["MOCQL"][1], **kwargs})
    policy_kwargs = small_policy_kwargs("MSEPolicy")
    return PRMORL("MSEPolicy", dataset=tradeoff_dataset(50), device="cpu", policy_kwargs=policy_kwargs, **kwargs)


@pytest.mark.parametrize("cls", [PRMORL, MOCQL])
@pytest.mark.parametrize("fast", [True, False])
def test_default_follows_the_hardware(cpu_bf16, fast, cls, tmp_path):
    cpu_bf16(fast, False)
    model = small_model(cls)
    assert model.use_bf16 is None and model.bf16_enabled is fast and autocast_on(model) is fast
    # Saved as "follow the machine": the loading machine decides.
    model.save(tmp_path / "model.zip")
    cpu_bf16(not fast, False)
    loaded = cls.load(tmp_path / "model.zip", dataset=tradeoff_dataset(50), device="cpu")
    assert loaded.use_bf16 is None and loaded.bf16_enabled is (not fast)


@pytest.mark.parametrize("cls", [PRMORL, MOCQL])
@pytest.mark.parametrize("use_bf16", [True, False])
def test_explicit_choice_wins(cpu_bf16, use_bf16, cls, tmp_path):
    cpu_bf16(not use_bf16, not use_bf16)
    model = small_model(cls, use_bf16=use_bf16)
    assert model.bf16_enabled is use_bf16 and autocast_on(model) is use_bf16
    model.save(tmp_path / "model.zip")
    loaded = cls.load(tmp_path / "model.zip", dataset=tradeoff_dataset(50), device="cpu")
    assert loaded.use_bf16 is use_bf16 and autocast_on(loaded) is use_bf16


def test_mocql_files_before_format_3_stay_float32(cpu_bf16, tmp_path):
    cpu_bf16(True, True)
    small_model(MOCQL).save(tmp_path / "model.zip")

    def as_format_2(data: dict) -> None:
        data["prmorl_format_version"] = 2
        del data["use_bf16"]

    old = edit_model_data(tmp_path / "model.zip", as_format_2, tmp_path / "old.zip")
    loaded = MOCQL.load(old, device="cpu")
    assert loaded.use_bf16 is False and not autocast_on(loaded)
    assert MOCQL.load(tmp_path / "model.zip", device="cpu").use_bf16 is None
