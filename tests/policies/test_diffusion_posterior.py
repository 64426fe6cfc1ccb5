"""The diffusion tables match the DDPM forward process and its posterior q(x_{t-1} | x_t, x_0), derived by Bayes."""

from __future__ import annotations

import math

import numpy as np

from sb3_prmorl.diffusion import GaussianDiffusion, vp_beta_schedule

T = 3


def test_tables_match_the_posterior_by_bayes():
    diffusion = GaussianDiffusion(condition_dim=1, action_dim=1, n_steps=T)
    betas = vp_beta_schedule(T)
    alpha_bar = np.array([math.prod(1.0 - betas[: step + 1]) for step in range(T)])
    forward = {
        "sqrt_alphas_cumprod": np.sqrt(alpha_bar),
        "sqrt_one_minus_alphas_cumprod": np.sqrt(1.0 - alpha_bar),
        "sqrt_recip_alphas_cumprod": 1.0 / np.sqrt(alpha_bar),
        "sqrt_recipm1_alphas_cumprod": np.sqrt((1.0 - alpha_bar) / alpha_bar),
    }
    for name, expected in forward.items():
        np.testing.assert_allclose(getattr(diffusion, name).numpy(), expected, rtol=1e-5, err_msg=name)

    # Step 1 (index 0): x_0 is known, so the posterior is x_0 itself.
    assert diffusion.posterior_mean_coef1[0].item() == 1.0 and diffusion.posterior_mean_coef2[0].item() == 0.0
    for step in range(1, T):
        # q(x_t | x_{t-1}) = N(sqrt(alpha_t) x_{t-1}, beta_t) times q(x_{t-1} | x_0) = N(sqrt(abar_{t-1}) x_0,
        # 1 - abar_{t-1}): a Gaussian in x_{t-1} whose precision is the sum of the two's.
        beta, previous = betas[step], alpha_bar[step - 1]
        precision = (1.0 - beta) / beta + 1.0 / (1.0 - previous)
        x0_coefficient = math.sqrt(previous) / (1.0 - previous) / precision
        xt_coefficient = math.sqrt(1.0 - beta) / beta / precision
        assert math.isclose(diffusion.posterior_mean_coef1[step].item(), x0_coefficient, rel_tol=1e-5), step
        assert math.isclose(diffusion.posterior_mean_coef2[step].item(), xt_coefficient, rel_tol=1e-5), step
        assert math.isclose(diffusion.posterior_log_std[step].item(), -0.5 * math.log(precision), rel_tol=1e-5), step
