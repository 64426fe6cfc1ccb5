"""use_bf16=None (the default) follows the hardware; False and True are kept as given, also through save/load."""

import pytest
import torch as th

import sb3_prmorl.precision as precision
from sb3_prmorl import PRMORL
from sb3_prmorl.toy import small_policy_kwargs, tradeoff_dataset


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


def autocast_on(model: PRMORL) -> bool:
    with model._autocast():
        return th.is_autocast_enabled("cpu")


def small_model(**kwargs) -> PRMORL:
    policy_kwargs = small_policy_kwargs("MSEPolicy")
    return PRMORL("MSEPolicy", dataset=tradeoff_dataset(50), device="cpu", policy_kwargs=policy_kwargs, **kwargs)


@pytest.mark.parametrize("fast", [True, False])
def test_default_follows_the_hardware(cpu_bf16, fast, tmp_path):
    cpu_bf16(fast, False)
    model = small_model()
    assert model.use_bf16 is None and model.bf16_enabled is fast and autocast_on(model) is fast
    # Saved as "follow the machine": the loading machine decides.
    model.save(tmp_path / "model.zip")
    cpu_bf16(not fast, False)
    loaded = PRMORL.load(tmp_path / "model.zip", dataset=tradeoff_dataset(50), device="cpu")
    assert loaded.use_bf16 is None and loaded.bf16_enabled is (not fast)


@pytest.mark.parametrize("use_bf16", [True, False])
def test_explicit_choice_wins(cpu_bf16, use_bf16, tmp_path):
    cpu_bf16(not use_bf16, not use_bf16)
    model = small_model(use_bf16=use_bf16)
    assert model.bf16_enabled is use_bf16 and autocast_on(model) is use_bf16
    model.save(tmp_path / "model.zip")
    loaded = PRMORL.load(tmp_path / "model.zip", dataset=tradeoff_dataset(50), device="cpu")
    assert loaded.use_bf16 is use_bf16 and autocast_on(loaded) is use_bf16
