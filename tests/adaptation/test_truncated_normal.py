"""The truncated Gaussian of weight adaptation: a normalised density, a zero-mean score, correct samples."""

import math

import numpy as np
import pytest
import torch as th

from sb3_prmorl.adaptation import sample_truncated_normal, truncated_normal_log_prob

LOW, HIGH = 0.2, 1.0


@pytest.mark.parametrize(("mean", "std"), [(0.6, 0.2), (0.25, 0.3), (0.95, 0.05), (0.5, 1.0)])
def test_density_integrates_to_one_and_score_has_zero_mean(mean, std):
    x = th.linspace(LOW, HIGH, 100_001, dtype=th.float64)
    # One parameter copy per point, so a single backward gives the score at every point.
    mu = th.full_like(x, mean, requires_grad=True)
    log_sigma = th.full_like(x, np.log(std), requires_grad=True)
    log_prob = truncated_normal_log_prob(x, mu, log_sigma.exp(), LOW, HIGH)
    log_prob.sum().backward()
    density = log_prob.detach().exp()
    assert th.trapezoid(density, x).item() == pytest.approx(1.0, abs=1e-6)
    # E[score] = d/d theta of the integral of p = 0; this holds only with the normaliser's gradient included.
    for score in (mu.grad, log_sigma.grad):
        assert score.abs().max() > 0.1
        assert th.trapezoid(density * score, x).item() == pytest.approx(0.0, abs=1e-4)
    naive_score_mu = (x - mean) / std**2  # the untruncated score
    if mean != 0.6:  # truncation off-centre: the untruncated score is biased
        assert abs(th.trapezoid(density * naive_score_mu, x).item()) > 0.05


def truncated_normal_moments(mean: float, std: float, low: float, high: float) -> tuple[float, float]:
    """Mean and standard deviation of N(mean, std^2) truncated to [low, high], in closed form."""
    alpha, beta = (low - mean) / std, (high - mean) / std
    pdf = [math.exp(-0.5 * z * z) / math.sqrt(2 * math.pi) for z in (alpha, beta)]
    mass = 0.5 * (math.erf(beta / math.sqrt(2)) - math.erf(alpha / math.sqrt(2)))
    shift = (pdf[0] - pdf[1]) / mass
    variance = std**2 * (1 + (alpha * pdf[0] - beta * pdf[1]) / mass - shift**2)
    return mean + std * shift, math.sqrt(variance)


def test_moments_formula_against_a_quadrature():
    x = np.linspace(LOW, HIGH, 200_001)
    density = np.exp(-0.5 * ((x - 0.3) / 0.2) ** 2)
    density /= np.trapezoid(density, x)
    mean = np.trapezoid(x * density, x)
    std = np.sqrt(np.trapezoid((x - mean) ** 2 * density, x))
    assert truncated_normal_moments(0.3, 0.2, LOW, HIGH) == pytest.approx((mean, std), abs=1e-7)


def test_samples_follow_the_truncated_normal():
    mean = th.tensor([0.3, 0.6, 0.9], dtype=th.float64)
    std = th.tensor([0.2, 0.1, 0.3], dtype=th.float64)
    draws = sample_truncated_normal(mean, std, LOW, HIGH, 40_000, th.Generator().manual_seed(0))
    assert draws.shape == (3, 40_000)
    assert draws.min() >= LOW and draws.max() <= HIGH
    for row in range(3):
        m, s = mean[row].item(), std[row].item()
        reference_mean, reference_std = truncated_normal_moments(m, s, LOW, HIGH)
        assert draws[row].mean().item() == pytest.approx(reference_mean, abs=4e-3)
        assert draws[row].std().item() == pytest.approx(reference_std, abs=4e-3)
