"""P(w | tau): exactly w_tau at theta = 0, the whole simplex at theta >= 0.5, the cosine bound in between."""

import numpy as np
import pytest
import torch as th

from sb3_prmorl.preferences import sample_near_preferences


def cosine_distance(a, b):
    return 1 - (a * b).sum(1) / (a.norm(dim=1) * b.norm(dim=1))


@pytest.mark.parametrize("n_objectives", [2, 3])
def test_theta_zero_is_exact(n_objectives):
    anchors = th.distributions.Dirichlet(th.ones(n_objectives)).sample((500,))
    assert th.equal(sample_near_preferences(anchors, 0.0), anchors)


@pytest.mark.parametrize("n_objectives", [2, 3])
def test_large_theta_covers_simplex(n_objectives):
    anchors = th.zeros(20_000, n_objectives)
    anchors[:, 0] = 1.0
    samples = sample_near_preferences(anchors, 0.5, generator=th.Generator().manual_seed(0))
    assert th.allclose(samples.sum(1), th.ones(len(samples)))
    # Uniform on the simplex: every vertex region is visited and the mean is the centre.
    np.testing.assert_allclose(samples.mean(0).numpy(), np.full(n_objectives, 1 / n_objectives), atol=0.01)
    assert (samples.max(1).values > 0.97).sum() > 0 and (samples[:, 1] > 0.95).any()


@pytest.mark.parametrize("n_objectives", [2, 3])
@pytest.mark.parametrize("theta", [0.01, 0.05, 0.2])
def test_cosine_bound_holds(n_objectives, theta):
    generator = th.Generator().manual_seed(1)
    anchors = th.distributions.Dirichlet(th.ones(n_objectives)).sample((3000,))
    anchors[:10] = th.eye(n_objectives)[0]  # a vertex: the cap is cut by the simplex boundary
    samples = sample_near_preferences(anchors, theta, generator=generator)
    assert (samples >= 0).all() and th.allclose(samples.sum(1), th.ones(len(samples)))
    assert (cosine_distance(samples, anchors) <= 2 * theta + 1e-5).all()
    assert (cosine_distance(samples, anchors) > 0.2 * theta).float().mean() > 0.3  # not collapsed on the anchor


def test_uniform_within_the_cap():
    # Two objectives, anchor (0.5, 0.5): the admissible w1 form an interval, and w1 must be uniform on it.
    theta = 0.05
    anchors = th.full((40_000, 2), 0.5)
    samples = sample_near_preferences(anchors, theta, generator=th.Generator().manual_seed(2))[:, 0].numpy()
    half_angle = np.arccos(1 - 2 * theta)
    low = 1 / (1 + np.tan(np.pi / 4 + half_angle))
    assert samples.min() >= low - 1e-6 and samples.max() <= 1 - low + 1e-6
    counts, _ = np.histogram(samples, bins=10, range=(low, 1 - low))
    assert counts.min() > 0.85 * counts.mean()
