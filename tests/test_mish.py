"""The one-exponential Mish equals torch's Mish, forward and backward, including large and small inputs."""

import torch as th
from torch.nn import functional as F

from sb3_prmorl.activations import Mish, mish


def test_matches_torch_mish():
    x = th.cat((th.linspace(-60, 60, 2001), th.randn(5000) * 4))
    x_ref, x_new = x.clone().requires_grad_(True), x.clone().requires_grad_(True)
    th.testing.assert_close(mish(x_new), F.mish(x_ref), atol=2e-6, rtol=1e-5)
    grad = th.randn_like(x)
    F.mish(x_ref).backward(grad)
    mish(x_new).backward(grad)
    th.testing.assert_close(x_new.grad, x_ref.grad, atol=5e-6, rtol=1e-4)
    assert th.isfinite(x_new.grad).all()


def test_gradcheck_and_module():
    x = (th.randn(64, dtype=th.float64) * 5).requires_grad_(True)
    assert th.autograd.gradcheck(mish, (x,))
    assert th.equal(Mish()(x.detach()), mish(x.detach()))
