"""A conditional flow-matching model over actions (Flow Q-learning's behaviour flow): velocity network and sampler.

The flow carries Gaussian noise ``x_0 ~ N(0, I)`` to a data action ``x_1`` along the straight path
``x_t = (1 - t) x_0 + t x_1``, whose velocity is ``x_1 - x_0``; a network ``v(x_t, t, condition)`` learns it by
plain regression, and sampling integrates it with Euler steps from ``t = 0`` to ``t = 1``. Park, Li and Levine,
"Flow Q-learning", ICML 2025.

The network can output that velocity (FQL's form, ``prediction="velocity"``) or the clean action ``a_hat(x_t, t)``
(``prediction="action"``), from which the velocity is ``(a_hat - x_t) / (1 - t)``: the same flow, as each form's
regression has the same minimiser. They learn at different speeds. The velocity target ``x_1 - x_0`` carries the
full noise ``x_0`` in it, and the action's dependence on the condition is a small part of it; the action target is
the data action itself, and at ``t = 0`` its regression is plain behaviour cloning of the conditional mean. On the
D4MORL HalfCheetah amateur data, after 3,000 behaviour-cloning steps, the action form's Euler output at ``z = 0``
is nearly as close to the data actions as a squared-error MLP's (0.0106 against 0.0091; the velocity form 0.0135),
and it responds to the preference as much (0.0115 against 0.0115; the velocity form 0.0028, a fourth):
``benchmarks/flow_prediction.py``.
"""

from __future__ import annotations

import torch as th
from torch import nn

#: What the flow's network outputs.
PREDICTIONS = ("action", "velocity")
#: Euler steps of the sampler: FQL takes 10; 5 gave the same fronts on D4MORL HalfCheetah amateur (3 seeds) at 1.2
#: times the Flow policy's training steps per second (docs/benchmarks/speed.md).
DEFAULT_EULER_STEPS = 5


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
    :param prediction: what the network outputs: ``"action"`` (the clean action) or ``"velocity"`` (FQL's)
    """

    def __init__(
        self,
        condition_dim: int,
        action_dim: int,
        n_steps: int = DEFAULT_EULER_STEPS,
        hidden_dim: int = 256,
        n_layers: int = 3,
        max_action: float = 1.0,
        prediction: str = "action",
    ) -> None:
        super().__init__()
        if n_steps < 1:
            raise ValueError(f"the flow needs at least one Euler step, got n_steps={n_steps}")
        if prediction not in PREDICTIONS:
            raise ValueError(f"prediction must be one of {PREDICTIONS}, got {prediction!r}")
        self.prediction = prediction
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
        The per-sample flow-matching loss, averaged over action dimensions: ``||a_hat(x_t, t) - x_1||^2`` for the
        action form, ``||v(x_t, t) - (x_1 - x_0)||^2`` for the velocity form.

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
        target = actions if self.prediction == "action" else actions - noise
        return (self.velocity(path, times, condition) - target).pow(2).mean(dim=1)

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
            time = index * step
            times = th.full((batch, 1), time, device=condition.device, dtype=x.dtype)
            output = self.velocity(x, times, condition)
            # The Euler steps stop at t = 1 - step, so the action form's 1 / (1 - t) stays at most n_steps.
            x = x + step * (output if self.prediction == "velocity" else (output - x) / (1.0 - time))
        return x.clamp(-self.max_action, self.max_action)
