"""A conditional DDPM over actions (Diffusion-QL style): VP noise schedule, epsilon-prediction denoiser, sampler.

The reverse chain is differentiable, so a critic's gradient can flow through sampled actions into the denoiser.
"""

from __future__ import annotations

import math

import numpy as np
import torch as th
from torch import nn
from torch.nn import functional as F

from sb3_prmorl.activations import Mish

#: Denoising steps T: the paper's and Diffusion-QL's 5.
DEFAULT_DIFFUSION_STEPS = 5


def vp_beta_schedule(n_steps: int, beta_min: float = 0.1, beta_max: float = 10.0) -> np.ndarray:
    """
    The discretised variance-preserving schedule of Diffusion-QL.

    :param n_steps: number of diffusion steps T
    :param beta_min: beta at t = 0
    :param beta_max: beta at t = 1
    :return: betas, shape ``(n_steps,)``
    """
    t = np.arange(1, n_steps + 1, dtype=np.float64)
    alpha = np.exp(-beta_min / n_steps - 0.5 * (beta_max - beta_min) * (2 * t - 1) / n_steps**2)
    return 1.0 - alpha


class SinusoidalTimeEmbedding(nn.Module):
    """Transformer-style sinusoidal embedding of the integer diffusion step."""

    def __init__(self, dim: int) -> None:
        super().__init__()
        half = dim // 2
        scale = math.log(10_000) / (half - 1)
        self.register_buffer("frequencies", th.exp(th.arange(half, dtype=th.float32) * -scale), persistent=False)

    def forward(self, steps: th.Tensor) -> th.Tensor:
        angles = steps.float()[:, None] * self.frequencies[None, :]
        return th.cat((angles.sin(), angles.cos()), dim=-1)


class Denoiser(nn.Module):
    """
    Epsilon-prediction MLP on ``[x_t, time embedding, condition]`` (Mish activations).

    :param action_dim: size of the action being denoised
    :param condition_dim: size of the conditioning vector (normalised state and w_hat)
    :param hidden_dim: width of the hidden layers
    :param n_layers: number of hidden layers
    :param time_dim: size of the time embedding (sinusoidal ``time_dim`` -> ``2 * time_dim`` -> ``time_dim``)
    """

    def __init__(
        self, action_dim: int, condition_dim: int, hidden_dim: int = 256, n_layers: int = 3, time_dim: int = 16
    ) -> None:
        super().__init__()
        self.time_mlp = nn.Sequential(
            SinusoidalTimeEmbedding(time_dim),
            nn.Linear(time_dim, 2 * time_dim),
            Mish(),
            nn.Linear(2 * time_dim, time_dim),
        )
        layers: list[nn.Module] = []
        in_dim = action_dim + time_dim + condition_dim
        for _ in range(n_layers):
            layers += [nn.Linear(in_dim, hidden_dim), Mish()]
            in_dim = hidden_dim
        layers.append(nn.Linear(in_dim, action_dim))
        self.net = nn.Sequential(*layers)

    def forward(self, noisy_action: th.Tensor, time_embedding: th.Tensor, condition: th.Tensor) -> th.Tensor:
        """
        :param noisy_action: ``x_t``, shape ``(batch, action_dim)``
        :param time_embedding: ``time_mlp(t)`` per row, shape ``(batch, time_dim)`` (see :meth:`embed_steps`)
        :param condition: shape ``(batch, condition_dim)``
        :return: the predicted noise, shape ``(batch, action_dim)``
        """
        return self.net(th.cat((noisy_action, time_embedding, condition), dim=-1))

    def embed_steps(self, n_steps: int, device: th.device) -> th.Tensor:
        """The time embedding of every step ``0 .. n_steps - 1``, shape ``(n_steps, time_dim)``."""
        return self.time_mlp(th.arange(n_steps, device=device))


class GaussianDiffusion(nn.Module):
    """
    A conditional DDPM policy ``p(a | condition)`` with T denoising steps.

    :param condition_dim: size of the conditioning vector
    :param action_dim: action size (actions live in ``[-max_action, max_action]``)
    :param n_steps: number of diffusion steps T
    :param hidden_dim: denoiser width
    :param n_layers: denoiser depth
    :param time_dim: size of the time embedding
    :param beta_min: VP schedule's beta_min
    :param beta_max: VP schedule's beta_max
    :param max_action: x0 is clipped to ``[-max_action, max_action]`` at each reverse step
    """

    def __init__(
        self,
        condition_dim: int,
        action_dim: int,
        n_steps: int = DEFAULT_DIFFUSION_STEPS,
        hidden_dim: int = 256,
        n_layers: int = 3,
        time_dim: int = 16,
        beta_min: float = 0.1,
        beta_max: float = 10.0,
        max_action: float = 1.0,
    ) -> None:
        super().__init__()
        self.action_dim = action_dim
        self.n_steps = n_steps
        self.max_action = max_action
        self.denoiser = Denoiser(action_dim, condition_dim, hidden_dim, n_layers, time_dim)

        betas = vp_beta_schedule(n_steps, beta_min, beta_max)
        alphas_cumprod = np.cumprod(1.0 - betas)
        alphas_cumprod_prev = np.concatenate(([1.0], alphas_cumprod[:-1]))
        posterior_variance = betas * (1.0 - alphas_cumprod_prev) / (1.0 - alphas_cumprod)
        tables = {
            "sqrt_alphas_cumprod": np.sqrt(alphas_cumprod),
            "sqrt_one_minus_alphas_cumprod": np.sqrt(1.0 - alphas_cumprod),
            "sqrt_recip_alphas_cumprod": np.sqrt(1.0 / alphas_cumprod),
            "sqrt_recipm1_alphas_cumprod": np.sqrt(1.0 / alphas_cumprod - 1.0),
            "posterior_mean_coef1": betas * np.sqrt(alphas_cumprod_prev) / (1.0 - alphas_cumprod),
            "posterior_mean_coef2": (1.0 - alphas_cumprod_prev) * np.sqrt(1.0 - betas) / (1.0 - alphas_cumprod),
            # The first posterior variance is 0; clip it so its log stays finite (it is never used for noise).
            "posterior_log_std": 0.5 * np.log(np.maximum(posterior_variance, 1e-20)),
        }
        for name, values in tables.items():
            self.register_buffer(name, th.tensor(values, dtype=th.float32), persistent=False)

    def loss(self, actions: th.Tensor, condition: th.Tensor) -> th.Tensor:
        """
        The per-sample epsilon-prediction loss at a random step (the behaviour-cloning term).

        :param actions: data actions, shape ``(batch, action_dim)``
        :param condition: shape ``(batch, condition_dim)``
        :return: shape ``(batch,)``
        """
        batch = actions.shape[0]
        steps = th.randint(0, self.n_steps, (batch,), device=actions.device)
        noise = th.randn_like(actions)
        noisy = (
            self.sqrt_alphas_cumprod[steps, None] * actions + self.sqrt_one_minus_alphas_cumprod[steps, None] * noise
        )
        # Embed the T distinct steps once and look rows up, rather than run the time MLP on every row.
        time_embedding = self.denoiser.embed_steps(self.n_steps, actions.device)[steps]
        return F.mse_loss(self.denoiser(noisy, time_embedding, condition), noise, reduction="none").mean(dim=1)

    def sample(self, condition: th.Tensor, noise: th.Tensor | None = None) -> th.Tensor:
        """
        Run the reverse chain from Gaussian noise; differentiable with respect to the denoiser.

        :param condition: shape ``(batch, condition_dim)``
        :param noise: the chain's standard normal draws in the order it uses them, shape
            ``(batch, n_steps, action_dim)``: ``noise[:, 0]`` is the starting ``x_T``, ``noise[:, i]`` the noise
            added after the ``i``-th denoising step (the last step adds none). ``None`` draws them from torch's
            generator.
        :return: actions, shape ``(batch, action_dim)``
        """
        batch = condition.shape[0]
        x = th.randn(batch, self.action_dim, device=condition.device) if noise is None else noise[:, 0]
        time_table = self.denoiser.embed_steps(self.n_steps, condition.device)
        for index, step in enumerate(reversed(range(self.n_steps))):
            epsilon = self.denoiser(x, time_table[step].expand(batch, -1), condition)
            x0 = self.sqrt_recip_alphas_cumprod[step] * x - self.sqrt_recipm1_alphas_cumprod[step] * epsilon
            x0 = x0.clamp(-self.max_action, self.max_action)
            mean = self.posterior_mean_coef1[step] * x0 + self.posterior_mean_coef2[step] * x
            if step == 0:
                x = mean
            else:
                draw = th.randn_like(x) if noise is None else noise[:, index + 1]
                x = mean + self.posterior_log_std[step].exp() * draw
        return x.clamp(-self.max_action, self.max_action)
