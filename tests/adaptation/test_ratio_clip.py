"""
Adaptation's ``ratio_clip`` clips as PPO does, in the right direction: a draw whose importance ratio has risen
beyond ``1 + eps`` with a positive advantage, or fallen below ``1 - eps`` with a negative one, adds nothing to the
update; a draw whose ratio moved the other way keeps its whole ``rho A``. Checked against hand computations.
"""

import math

import pytest
import torch as th

from sb3_prmorl.adaptation import clipped_surrogate, truncated_normal_log_prob

EPS = 0.2
LOW, HIGH = 0.2, 1.0


def test_each_side_of_the_clip_by_hand() -> None:
    #        above 1 + eps, A > 0 | above, A < 0 | below 1 - eps, A > 0 | below, A < 0 | inside
    ratio = th.tensor([1.5, 1.5, 0.5, 0.5, 1.1], dtype=th.float64, requires_grad=True)
    advantages = th.tensor([1.0, -1.0, 1.0, -1.0, 2.0], dtype=th.float64)
    surrogate = clipped_surrogate(ratio, advantages, EPS)
    # min(rho A, clip(rho) A): 1.2 (clipped), -1.5 (kept), 0.5 (kept), -0.8 (clipped), 2.2 (inside the clip).
    assert surrogate.tolist() == pytest.approx([1.2, -1.5, 0.5, -0.8, 2.2])
    surrogate.sum().backward()
    # The clipped draws give no gradient; the others give A.
    assert ratio.grad.tolist() == pytest.approx([0.0, -1.0, 1.0, 0.0, 2.0])


def test_without_a_clip_every_draw_keeps_rho_a() -> None:
    ratio = th.tensor([1.5, 1.5, 0.5, 0.5], dtype=th.float64)
    advantages = th.tensor([1.0, -1.0, 1.0, -1.0])
    assert clipped_surrogate(ratio, advantages, None).tolist() == pytest.approx([1.5, -1.5, 0.5, -0.5])


def _normal_cdf(z: float) -> float:
    return 0.5 * (1.0 + math.erf(z / math.sqrt(2.0)))


def _truncated_density(x: float, mean: float, std: float) -> float:
    mass = _normal_cdf((HIGH - mean) / std) - _normal_cdf((LOW - mean) / std)
    return math.exp(-0.5 * ((x - mean) / std) ** 2) / (std * math.sqrt(2.0 * math.pi) * mass)


@pytest.mark.parametrize("ratio_clip", [EPS, None])
def test_the_gradient_on_the_mean_by_hand(ratio_clip: float | None) -> None:
    # The draws of an iteration that began at mu = 0.5; Adam's steps have moved mu to 0.6 (sigma 0.2 throughout).
    old_mean, mean, std = 0.5, 0.6, 0.2
    draws = [0.9, 0.3, 0.9, 0.3]
    advantages = [1.0, 1.0, -1.0, -1.0]
    ratios = [_truncated_density(x, mean, std) / _truncated_density(x, old_mean, std) for x in draws]
    assert ratios[0] > 1 + EPS and ratios[1] < 1 - EPS  # 2.33 and 0.52
    # d log p / d mu = (x - mu) / sigma^2 - (phi(alpha) - phi(beta)) / (sigma Z); at mu = 0.6 the range is
    # symmetric about mu (alpha = -2, beta = 2), so the normaliser's term is zero.
    scores = [(x - mean) / std**2 for x in draws]
    # Clipped: draw 0 (ratio above 1 + eps, A > 0) and draw 3 (below 1 - eps, A < 0) drop out of the gradient.
    kept = [1, 2] if ratio_clip is not None else [0, 1, 2, 3]
    expected = -sum(ratios[k] * advantages[k] * scores[k] for k in kept) / len(draws)

    mu = th.tensor(mean, dtype=th.float64, requires_grad=True)
    sigma = th.tensor(std, dtype=th.float64)
    x = th.tensor(draws, dtype=th.float64)
    old_log_prob = truncated_normal_log_prob(x, th.tensor(old_mean, dtype=th.float64), sigma, LOW, HIGH)
    ratio = th.exp(truncated_normal_log_prob(x, mu, sigma, LOW, HIGH) - old_log_prob)
    assert ratio.tolist() == pytest.approx(ratios)
    loss = -clipped_surrogate(ratio, th.tensor(advantages, dtype=th.float64), ratio_clip).mean()
    loss.backward()
    assert mu.grad.item() == pytest.approx(expected, rel=1e-9)
