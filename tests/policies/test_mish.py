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


def test_inference_form_matches_torch_mish():
    # Without autograd mish takes the fused x - 2x/d form: it must give torch's values too, in float32 and bf16.
    x = th.cat((th.linspace(-60, 60, 2001), th.randn(5000) * 4))
    with th.no_grad():
        th.testing.assert_close(mish(x), F.mish(x), atol=2e-6, rtol=1e-5)
        x16 = x.bfloat16()
        th.testing.assert_close(mish(x16).float(), F.mish(x16.float()), atol=0.05, rtol=0.02)
    th.testing.assert_close(mish(x), mish(x.clone().requires_grad_(True)).detach(), atol=2e-6, rtol=1e-5)
