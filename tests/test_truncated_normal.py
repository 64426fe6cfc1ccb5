"""The truncated Gaussian of weight adaptation: a normalised density, a zero-mean score, correct samples."""

import numpy as np
import pytest
import torch as th
from scipy import stats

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


def test_samples_follow_scipy_truncnorm():
    mean = th.tensor([0.3, 0.6, 0.9], dtype=th.float64)
    std = th.tensor([0.2, 0.1, 0.3], dtype=th.float64)
    draws = sample_truncated_normal(mean, std, LOW, HIGH, 40_000, th.Generator().manual_seed(0))
    assert draws.shape == (3, 40_000)
    assert draws.min() >= LOW and draws.max() <= HIGH
    for row in range(3):
        m, s = mean[row].item(), std[row].item()
        reference = stats.truncnorm((LOW - m) / s, (HIGH - m) / s, loc=m, scale=s)
        assert draws[row].mean().item() == pytest.approx(reference.mean(), abs=4e-3)
        assert draws[row].std().item() == pytest.approx(reference.std(), abs=4e-3)
