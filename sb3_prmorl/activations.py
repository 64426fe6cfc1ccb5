"""Mish, computed with one exponential and few buffers: the critics' and the denoiser's activation, a hot spot.

``mish(x) = x * tanh(softplus(x))``, and ``tanh(log(1 + e^x)) = 1 - 2 / d`` with ``d = (1 + e^x)^2 + 1``.
PyTorch's CPU kernels for ``mish`` and ``softplus`` go through ``log1p`` and run several times slower than
``exp``. This form gives the same values (to float rounding) at a fraction of the cost, forward and backward.
Each fresh buffer of an activation-sized tensor costs about as much as an arithmetic pass (the allocator hands
out new pages), so ``d`` is built in place in one buffer; without autograd, ``x - 2 x / d`` is one fused
``addcdiv`` (measured on (2048, 256) float32, 1 thread: 1.6 ns per element against 5.7 for the autograd form).
"""

from __future__ import annotations

import torch as th
from torch import nn

#: Above this input, ``tanh(softplus(x))`` is 1 in float32; clamping keeps ``e^x`` finite.
_EXP_CLAMP = 20.0


def _denominator(x: th.Tensor) -> th.Tensor:
    """``(1 + e^x)^2 + 1`` in one new buffer."""
    d = x.clamp(max=_EXP_CLAMP).exp_().add_(1.0)
    return d.mul_(d).add_(1.0)


class _MishFunction(th.autograd.Function):
    @staticmethod
    def forward(ctx: th.autograd.function.FunctionCtx, x: th.Tensor) -> th.Tensor:
        t = _denominator(x).reciprocal_().mul_(-2.0).add_(1.0)  # tanh(softplus(x))
        ctx.save_for_backward(x, t)
        return x * t

    @staticmethod
    def backward(ctx: th.autograd.function.FunctionCtx, grad_output: th.Tensor) -> th.Tensor:
        x, t = ctx.saved_tensors  # type: ignore[attr-defined]
        # d/dx [x tanh(softplus(x))] = t + x sigmoid(x) (1 - t^2)
        grad = th.sigmoid(x).mul_(x).mul_(1.0 - t * t).add_(t)
        return grad.mul_(grad_output)


def mish(x: th.Tensor) -> th.Tensor:
    """``x * tanh(softplus(x))``, differentiable."""
    if th.is_grad_enabled() and x.requires_grad:
        return _MishFunction.apply(x)
    return th.addcdiv(x, x, _denominator(x), value=-2.0)


class Mish(nn.Module):
    """:func:`mish` as a module, a drop-in for ``torch.nn.Mish``."""

    def forward(self, x: th.Tensor) -> th.Tensor:
        return mish(x)
