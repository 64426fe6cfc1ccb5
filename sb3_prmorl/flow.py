"""A conditional flow-matching model over actions (Flow Q-learning's behaviour flow): velocity network and sampler.

The flow carries Gaussian noise ``x_0 ~ N(0, I)`` to a data action ``x_1`` along the straight path
``x_t = (1 - t) x_0 + t x_1``, whose velocity is ``x_1 - x_0``; a network ``v(x_t, t, condition)`` learns it by
plain regression, and sampling integrates it with Euler steps from ``t = 0`` to ``t = 1``. Park, Li and Levine,
"Flow Q-learning", ICML 2025.
"""

from __future__ import annotations

import torch as th
from torch import nn


class VelocityField(nn.Module):
    """
    The velocity MLP ``v(x_t, t, condition)`` with FQL's GELU activations (the exact form: on this CPU a pass costs
    0.8 of Mish's); the time enters as one raw input in ``[0, 1]``.

    :param action_dim: size of the action
    :param condition_dim: size of the conditioning vector
    :param hidden_dim: width of the hidden layers
    :param n_layers: number of hidden layers
    """

    def __init__(self, action_dim: int, condition_dim: int, hidden_dim: int = 256, n_layers: int = 3) -> None:
        super().__init__()
        layers: list[nn.Module] = []
        in_dim = action_dim + 1 + condition_dim
        for _ in range(n_layers):
            layers += [nn.Linear(in_dim, hidden_dim), nn.GELU()]
            in_dim = hidden_dim
        layers.append(nn.Linear(in_dim, action_dim))
        self.net = nn.Sequential(*layers)

    def forward(self, x: th.Tensor, times: th.Tensor, condition: th.Tensor) -> th.Tensor:
        """
        :param x: points on the path, shape ``(batch, action_dim)``
        :param times: shape ``(batch, 1)``
        :param condition: shape ``(batch, condition_dim)``
        :return: the velocity, shape ``(batch, action_dim)``
        """
        return self.net(th.cat((x, times, condition), dim=-1))


class FlowMatching(nn.Module):
    """
    A conditional flow ``p(a | condition)`` from ``N(0, I)``, sampled with ``n_steps`` Euler steps.

    :param condition_dim: size of the conditioning vector
    :param action_dim: action size (samples are clipped to ``[-max_action, max_action]``)
    :param n_steps: Euler steps of the sampler
    :param hidden_dim: velocity network width
    :param n_layers: velocity network depth
    :param max_action: bound of the clip applied to the sampler's output
    """

    def __init__(
        self,
        condition_dim: int,
        action_dim: int,
        n_steps: int = 10,
        hidden_dim: int = 256,
        n_layers: int = 3,
        max_action: float = 1.0,
    ) -> None:
        super().__init__()
        if n_steps < 1:
            raise ValueError(f"the flow needs at least one Euler step, got n_steps={n_steps}")
        self.action_dim = action_dim
        self.n_steps = n_steps
        self.max_action = max_action
        self.velocity = VelocityField(action_dim, condition_dim, hidden_dim, n_layers)

    def loss(
        self,
        actions: th.Tensor,
        condition: th.Tensor,
        noise: th.Tensor | None = None,
        times: th.Tensor | None = None,
    ) -> th.Tensor:
        """
        The per-sample flow-matching loss ``||v(x_t, t) - (x_1 - x_0)||^2``, averaged over action dimensions.

        :param actions: data actions ``x_1``, shape ``(batch, action_dim)``
        :param condition: shape ``(batch, condition_dim)``
        :param noise: ``x_0``, shape ``(batch, action_dim)``; ``None`` draws it from ``N(0, I)``
        :param times: ``t``, shape ``(batch, 1)``; ``None`` draws it from ``U(0, 1)``
        :return: shape ``(batch,)``
        """
        if noise is None:
            noise = th.randn_like(actions)
        if times is None:
            times = th.rand(actions.shape[0], 1, device=actions.device)
        path = (1.0 - times) * noise + times * actions
        return (self.velocity(path, times, condition) - (actions - noise)).pow(2).mean(dim=1)

    def sample(self, condition: th.Tensor, noise: th.Tensor | None = None) -> th.Tensor:
        """
        Integrate the velocity from ``x_0 = noise`` with ``n_steps`` Euler steps, then clip to the action bounds.

        :param condition: shape ``(batch, condition_dim)``
        :param noise: the starting ``x_0``, shape ``(batch, action_dim)``; ``None`` draws it from ``N(0, I)``
        :return: actions, shape ``(batch, action_dim)``
        """
        batch = condition.shape[0]
        x = th.randn(batch, self.action_dim, device=condition.device) if noise is None else noise
        step = 1.0 / self.n_steps
        for index in range(self.n_steps):
            times = th.full((batch, 1), index * step, device=condition.device, dtype=x.dtype)
            x = x + step * self.velocity(x, times, condition)
        return x.clamp(-self.max_action, self.max_action)
