"""MO-CQL: a preference-conditioned SAC actor-critic with a scalarised conservative (CQL) critic penalty."""

from __future__ import annotations

import math
import os
from typing import Any, ClassVar

import torch as th
from stable_baselines3.common.type_aliases import GymEnv, Schedule

from sb3_prmorl.baselines.policies import MOCQLPolicy, TanhGaussianActor
from sb3_prmorl.data.dataset import MODataset
from sb3_prmorl.offline import OfflineMOAlgorithm
from sb3_prmorl.policies import VectorCritic, pessimistic_values


class MOCQL(OfflineMOAlgorithm):
    """
    MO-CQL: conservative Q-learning with a vector critic and a preference-conditioned Gaussian policy, a
    baseline of PRMORL.

    Papers: Lin, Q., et al. "Policy-regularized Offline Multi-objective Reinforcement Learning", AAMAS 2024,
    Appendix B; Kumar, A., et al. "Conservative Q-Learning for Offline Reinforcement Learning", NeurIPS 2020.
    Target preferences come from the buffer's ``P(w | tau)``; ``theta`` defaults to 1 (the whole simplex), the
    setting of the paper's Table 1 (its Appendix E.1 also reports theta = 0, which often does better).

    Critic (every member of the ensemble of :class:`~sb3_prmorl.policies.VectorCritic`): the squared error
    to the SAC target ``y = r + gamma (1 - terminal) (Q'(s', a') - temperature * log pi(a'|s'))``,
    ``a' ~ pi(s', w)``, where ``Q'`` is, per sample, the whole vector of the target member with the smaller
    ``w . Q'`` (as PRMORL does), plus the CQL(H) penalty
    ``cql_alpha * mean[logsumexp_i (w . Q(s, a_i) - log rho(a_i)) - w . Q(s, a_data)]`` over
    ``n_sampled_actions`` uniform actions and as many policy actions at ``s`` and at ``s'``, each weighted by its
    sampling density ``rho`` (CQL's importance-sampled logsumexp). The paper writes the penalty with the
    policy's expected value in place of the logsumexp; we follow CQL and SPEC. Actor (every step):
    ``mean[temperature * log pi(a|s, w) - min_i w . Q_i(s, a, w)]``, ``a ~ pi``. Temperature: SAC's automatic
    tuning towards the entropy ``target_entropy`` (``ent_coef="auto"``) or a fixed value. One learning rate serves
    actor, critic and temperature (CQL's reference code gives the actor a smaller one; pass a schedule to change).
    With ``use_bf16`` the network passes run under bfloat16 autocast and every loss is taken in float32.

    Cost: the penalty evaluates the critic on ``3 * n_sampled_actions`` actions per transition, so a gradient step
    costs about 30 PRMORL critic steps at the default ``n_sampled_actions = 10`` (measured on one thread of a
    busy 2-core CPU at HalfCheetah sizes: 1.3 steps/s against PRMORL-MSE's 20; bfloat16 autocast, the default on
    a CPU with AVX512-BF16 or AMX, makes it about 1.36 times faster, ``benchmarks/speed.py``).

    ``learn(total_timesteps)`` counts gradient steps; it never steps an environment.

    :param policy: ``"MlpPolicy"`` or a :class:`~sb3_prmorl.baselines.policies.MOCQLPolicy` subclass
    :param env: optional environment with a vector ``reward_space``; it checks the dataset's spaces and is the
        default environment of evaluation
    :param dataset: an :class:`~sb3_prmorl.data.MODataset` or a path to a dataset file; may be given later with
        :meth:`set_dataset`
    :param learning_rate: Adam learning rate of actor, critic and temperature, a float or an SB3 schedule
    :param lr_decay_steps: decay a float ``learning_rate`` to 0 along a cosine over this many gradient steps
        (however they are split into ``learn`` calls); ``None`` keeps it constant
    :param batch_size: transitions per gradient step
    :param tau: Polyak rate of the target critic
    :param gamma: discount factor
    :param n_steps: the critic targets look this many steps ahead along the data's trajectories (SB3's
        ``n_steps``, see :func:`~sb3_prmorl.buffers.n_step_transitions`); 1 is the one-step target
    :param theta: PrefID threshold of ``P(w | tau)`` (0: the behaviour preference; >= 0.5: the whole simplex)
    :param cql_alpha: weight of the conservative penalty (the paper tunes it in {1, 2, 5, 10, 20})
    :param n_sampled_actions: actions of each kind (uniform, policy at s, policy at s') in the logsumexp
    :param ent_coef: the temperature: ``"auto"`` (tuned, starting at 1), ``"auto_0.1"`` (tuned, starting at 0.1)
        or a float (fixed)
    :param target_entropy: the entropy the tuning aims at; ``"auto"``: ``-action_dim``
    :param backup_entropy: subtract the entropy term in the TD target (SAC's target; CQL implementations often
        leave it out offline)
    :param n_critics: size of the critic ensemble
    :param use_dataset_preferences: sample around the dataset's stored behaviour preferences instead of the
        ``R(tau) / ||R(tau)||_1`` estimate (with ``theta >= 0.5`` the anchors do not matter)
    :param use_bf16: bfloat16 autocast of the network passes in training and acting (parameters, optimiser state
        and losses stay float32); ``None`` (the default) turns it on where bfloat16 is fast
        (:func:`sb3_prmorl.precision.bf16_is_fast`), ``False`` keeps float32
    :param policy_kwargs: keyword arguments of the policy (``actor_kwargs``, ``critic_arch``)
    :param tensorboard_log: tensorboard log folder
    :param verbose: 0 silent, 1 training logs on stdout
    :param seed: seed of every random generator involved
    :param device: ``"auto"``, ``"cpu"``, ``"cuda"``...
    :param _init_setup_model: build the networks at construction
    """

    policy_aliases: ClassVar[dict[str, type[MOCQLPolicy]]] = {"MlpPolicy": MOCQLPolicy}
    #: No behaviour-cloning weight input (``predict_batch`` takes observations and preferences only).
    takes_bc_weight: ClassVar[bool] = False
    policy: MOCQLPolicy
    actor: TanhGaussianActor
    critic: VectorCritic
    critic_target: VectorCritic

    def __init__(
        self,
        policy: str | type[MOCQLPolicy] = "MlpPolicy",
        env: GymEnv | str | None = None,
        dataset: MODataset | str | os.PathLike | None = None,
        learning_rate: float | Schedule = 3e-4,
        lr_decay_steps: int | None = None,
        batch_size: int = 256,
        tau: float = 0.005,
        gamma: float = 0.995,
        n_steps: int = 1,
        theta: float = 1.0,
        cql_alpha: float = 5.0,
        n_sampled_actions: int = 10,
        ent_coef: str | float = "auto",
        target_entropy: str | float = "auto",
        backup_entropy: bool = True,
        n_critics: int = 2,
        use_dataset_preferences: bool = False,
        use_bf16: bool | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ) -> None:
        super().__init__(
            policy,
            env,
            dataset,
            learning_rate,
            lr_decay_steps=lr_decay_steps,
            batch_size=batch_size,
            tau=tau,
            gamma=gamma,
            n_steps=n_steps,
            theta=theta,
            use_dataset_preferences=use_dataset_preferences,
            use_bf16=use_bf16,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            seed=seed,
            device=device,
        )
        if cql_alpha < 0:
            raise ValueError(f"cql_alpha must be >= 0, got {cql_alpha}")
        if n_sampled_actions < 1:
            raise ValueError(f"n_sampled_actions must be >= 1, got {n_sampled_actions}")
        self.cql_alpha = float(cql_alpha)
        self.n_sampled_actions = int(n_sampled_actions)
        self.ent_coef = ent_coef
        self.target_entropy = target_entropy
        self.backup_entropy = backup_entropy
        self.n_critics = n_critics
        self.log_ent_coef: th.Tensor | None = None
        self.ent_coef_optimizer: th.optim.Optimizer | None = None
        if _init_setup_model:
            self._setup_model()

    def _policy_kwargs(self) -> dict[str, Any]:
        return {"n_objectives": self.n_objectives, "n_critics": self.n_critics, **self.policy_kwargs}

    def _setup_model(self) -> None:
        super()._setup_model()
        action_dim = self.policy.action_dim
        self.target_entropy = -float(action_dim) if self.target_entropy == "auto" else float(self.target_entropy)
        # SB3 SAC's convention: "auto" or "auto_<initial value>" tunes the temperature, a number fixes it.
        if isinstance(self.ent_coef, str) and self.ent_coef.startswith("auto"):
            initial = float(self.ent_coef.split("_")[1]) if "_" in self.ent_coef else 1.0
            if initial <= 0:
                raise ValueError(f"the initial temperature must be > 0, got {initial}")
            self.log_ent_coef = th.full((1,), math.log(initial), device=self.device).requires_grad_(True)
            self.ent_coef_optimizer = th.optim.Adam([self.log_ent_coef], lr=self.lr_schedule(1))
        else:
            if float(self.ent_coef) < 0:
                raise ValueError(f"ent_coef must be 'auto', 'auto_<value>' or a float >= 0, got {self.ent_coef}")
            self.ent_coef_tensor = th.tensor(float(self.ent_coef), device=self.device)

    def _create_aliases(self) -> None:
        self.actor = self.policy.actor
        self.critic = self.policy.critic
        self.critic_target = self.policy.critic_target

    # --- training -----------------------------------------------------------------------------------------

    def train(self, gradient_steps: int, batch_size: int = 256) -> None:
        """
        Run ``gradient_steps`` updates of temperature, critic and actor.

        :param gradient_steps: number of updates
        :param batch_size: transitions per update
        """
        if self.replay_buffer is None:
            raise RuntimeError("MOCQL has no dataset to train on: pass dataset=... or call set_dataset()")
        self.policy.set_training_mode(True)
        optimizers = [self.actor.optimizer, self.critic.optimizer]
        if self.ent_coef_optimizer is not None:
            optimizers.append(self.ent_coef_optimizer)
        self._update_learning_rate(optimizers)
        for _ in range(gradient_steps):
            self._n_updates += 1
            batch = self.replay_buffer.sample(batch_size)
            prefs = batch.preferences
            conditions = th.cat((batch.observations, prefs), dim=1)
            next_conditions = th.cat((batch.next_observations, prefs), dim=1)

            with self._autocast():
                policy_actions, log_prob = self.actor.sample_with_log_prob(conditions)
            log_prob = log_prob.float()
            if self.log_ent_coef is not None:
                assert self.ent_coef_optimizer is not None
                # Detached log-probabilities: this loss moves the temperature only.
                ent_coef_loss = -(self.log_ent_coef * (log_prob.detach() + self.target_entropy)).mean()
                self.ent_coef_optimizer.zero_grad(set_to_none=True)
                ent_coef_loss.backward()
                self.ent_coef_optimizer.step()
                ent_coef = self.log_ent_coef.detach().exp()
            else:
                ent_coef = self.ent_coef_tensor

            with th.no_grad():
                with self._autocast():
                    next_actions, next_log_prob = self.actor.sample_with_log_prob(next_conditions)
                    next_values = self.critic_target(th.cat((next_conditions, next_actions), dim=1))
                next_values, next_log_prob = next_values.float(), next_log_prob.float()
                next_value = pessimistic_values(next_values, prefs)
                if self.backup_entropy:
                    # The same bonus on every objective adds exactly -temperature * log pi to w . Q (w sums to 1).
                    next_value = next_value - ent_coef * next_log_prob[:, None]
                target = batch.rewards + batch.discounts * (1.0 - batch.dones) * next_value

            with self._autocast():
                values = self.critic(th.cat((conditions, batch.actions), dim=1))
            values = values.float()
            td_loss = (values - target).pow(2).mean(dim=(1, 2)).sum()
            data_utility = (values * prefs).sum(dim=-1)
            conservative = (self._sampled_logsumexp(conditions, next_conditions, prefs) - data_utility).mean(dim=1)
            critic_loss = td_loss + self.cql_alpha * conservative.sum()
            self.critic.optimizer.zero_grad(set_to_none=True)
            critic_loss.backward()
            self.critic.optimizer.step()

            # The updated critic scores the actor; its weights get no gradient from this loss.
            with self._autocast():
                q_policy = self.critic(th.cat((conditions, policy_actions), dim=1), detach_params=True)
            utility = (q_policy.float() * prefs).sum(dim=-1).min(dim=0).values
            actor_loss = (ent_coef * log_prob - utility).mean()
            self.actor.optimizer.zero_grad(set_to_none=True)
            actor_loss.backward()
            self.actor.optimizer.step()

            with th.no_grad():
                th._foreach_lerp_(list(self.critic_target.parameters()), list(self.critic.parameters()), self.tau)

            self.logger.record_mean("train/critic_loss", critic_loss.item())
            self.logger.record_mean("train/td_loss", td_loss.item())
            self.logger.record_mean("train/cql_penalty", conservative.mean().item())
            self.logger.record_mean("train/actor_loss", actor_loss.item())
            self.logger.record_mean("train/ent_coef", float(ent_coef))
            self.logger.record_mean("train/q_mean", values.mean().item())
        self.logger.record("train/n_updates", self._n_updates, exclude="tensorboard")

    def _sampled_logsumexp(self, conditions: th.Tensor, next_conditions: th.Tensor, prefs: th.Tensor) -> th.Tensor:
        """
        CQL(H)'s ``logsumexp_i (w . Q(s, a_i) - log rho(a_i))`` per member and sample over uniform actions and
        policy actions at ``s`` and ``s'``, all evaluated at ``s``; shape ``(n_critics, batch)``.
        """
        batch, n = conditions.shape[0], self.n_sampled_actions
        action_dim = self.policy.action_dim
        repeated = conditions.repeat_interleave(n, dim=0)
        with th.no_grad(), self._autocast():
            # Sampled actions are inputs of the penalty; only the critic learns from it.
            uniform = th.empty(batch * n, action_dim, device=self.device).uniform_(-1.0, 1.0)
            current, current_log_prob = self.actor.sample_with_log_prob(repeated)
            following, following_log_prob = self.actor.sample_with_log_prob(next_conditions.repeat_interleave(n, 0))
        uniform_log_prob = th.full((batch * n,), -action_dim * math.log(2.0), device=self.device)
        log_density = th.stack((uniform_log_prob, current_log_prob.float(), following_log_prob.float()))
        log_density = log_density.view(3, batch, n)
        sampled_actions = th.cat((uniform, current.to(uniform.dtype), following.to(uniform.dtype)))
        # All 3 * batch * n (state, action) pairs in one critic call.
        with self._autocast():
            values = self.critic(th.cat((repeated.repeat(3, 1), sampled_actions), dim=1)).float()
        utilities = (values * prefs.repeat_interleave(n, dim=0).repeat(3, 1)).sum(dim=-1)
        scores = utilities.view(-1, 3, batch, n) - log_density
        return th.logsumexp(scores.permute(0, 2, 1, 3).reshape(-1, batch, 3 * n), dim=-1)

    # --- saving -------------------------------------------------------------------------------------------

    def _upgrade_loaded(self, format_version: int) -> None:
        super()._upgrade_loaded(format_version)
        # Before format 3 MO-CQL had no use_bf16: it trained and acted in float32.
        if format_version < 3:
            self.use_bf16 = False

    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "actor", "critic", "critic_target"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        state_dicts = ["policy", "actor.optimizer", "critic.optimizer"]
        if self.ent_coef_optimizer is not None:
            return [*state_dicts, "ent_coef_optimizer"], ["log_ent_coef"]
        return state_dicts, ["ent_coef_tensor"]

    def temperature(self) -> float:
        """The current entropy temperature."""
        return float(self.log_ent_coef.detach().exp()) if self.log_ent_coef is not None else float(self.ent_coef_tensor)
