"""Mish, computed with one exponential: the critics' and the denoiser's activation, and a hot spot of the update.

``mish(x) = x * tanh(softplus(x))``, and ``tanh(log(1 + e^x)) = n / (n + 2)`` with ``n = e^x (e^x + 2)``.
PyTorch's CPU kernels for ``mish`` and ``softplus`` go through ``log1p`` and run several times slower than
``exp``; this form gives the same values (to float rounding) at a fraction of the cost, forward and backward.
"""

from __future__ import annotations

import torch as th
from torch import nn

#: Above this input, ``tanh(softplus(x))`` is 1 in float32; clamping keeps ``e^x`` finite.
_EXP_CLAMP = 20.0


class _MishFunction(th.autograd.Function):
    @staticmethod
    def forward(ctx: th.autograd.function.FunctionCtx, x: th.Tensor) -> th.Tensor:
        e = th.exp(x.clamp(max=_EXP_CLAMP))
        n = (e + 2.0).mul_(e)
        t = n.div_(n + 2.0)  # tanh(softplus(x))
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
    return _MishFunction.apply(x)


class Mish(nn.Module):
    """:func:`mish` as a module, a drop-in for ``torch.nn.Mish``."""

    def forward(self, x: th.Tensor) -> th.Tensor:
        return mish(x)
