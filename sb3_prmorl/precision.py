"""Whether a device runs bfloat16 matrix multiplies fast: the default of PRMORL's ``use_bf16``."""

from __future__ import annotations

from functools import cache

import torch as th


@cache
def _fast_bf16(device_type: str, index: int | None) -> bool:
    if device_type == "cuda":
        # Tensor cores with native bfloat16 start at compute capability 8.0 (A100); older GPUs emulate it.
        return th.cuda.is_available() and th.cuda.get_device_capability(index)[0] >= 8
    if device_type == "cpu":
        # AMX tiles or AVX512-BF16 instructions: oneDNN's bfloat16 kernels then beat float32 (private probes, so
        # a torch without them reads as no support).
        probes = ("_is_amx_tile_supported", "_is_avx512_bf16_supported")
        return any(getattr(th.cpu, probe, lambda: False)() for probe in probes)
    return False


def bf16_is_fast(device: th.device | str) -> bool:
    """
    ``True`` on a CUDA GPU of compute capability 8.0 or more, and on a CPU with AMX or AVX512-BF16.

    :param device: the device the networks run on
    """
    device = th.device(device)
    return _fast_bf16(device.type, device.index)
