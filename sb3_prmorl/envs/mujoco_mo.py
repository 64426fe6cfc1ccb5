"""
Vector-reward versions of the Gymnasium MuJoCo v5 locomotion envs.

Each class puts :class:`MOMujocoMixin` in front of a Gymnasium v5 env: the physics, observation and
``info`` stay the v5 env's, ``step`` returns the objectives as a float32 vector (mo-gymnasium's convention,
with ``reward_space``), and ``info["scalar_reward"]`` keeps v5's own scalar reward.

The objectives, observations and termination are written as *batched* functions of ``qpos`` / ``qvel``
(``batch_objectives``, ``batch_observations``, ``batch_terminated``): ``step`` calls them on a batch of
one, and :mod:`sb3_prmorl.rollout` calls the very same functions on states returned by
``mujoco.rollout``, so both ways of stepping give bit-identical results.

MuJoCo's solver warm start is disabled by default (``solver_warmstart=False``) in every env that the
batched ``"mujoco"`` backend of :mod:`sb3_prmorl.rollout` can step (those whose step depends on ``qpos`` /
``qvel`` only, :attr:`MOMujocoMixin.state_only`). The warm start carries the previous step's accelerations
inside ``mjData``; batched stepping shares one ``mjData`` per thread, so it could not reproduce a warm-started
env exactly. Without it, every step's constraint solve starts from the unconstrained acceleration: the same
physics within the solver tolerance, and slightly faster. ``MO-Ant-v2`` is stepped through Gymnasium only,
so turning the warm start off would buy it nothing and move it further from the physics PGMORL's policies were
trained in: there it stays on by default, as in Gymnasium and PGMORL.

Fidelity (``benchmarks/check_envs_vs_pgmorl.py``, ``benchmarks/results/reference_checks/check_envs_vs_pgmorl.json``):
rolling each PGMORL policy deterministically for one 500-step episode reproduces ``objs.txt`` within 0.35 % / 0.05 %
(run / energy, mean objective vector over 234 policies) on ``MO-HalfCheetah-v2`` and 2.2 % / 0.6 %
(174 policies) on ``MO-Swimmer-v2``, with or without the warm start. Hopper, Walker2d and Ant have no PGMORL
policies here to check against.

The reward space is ``env.unwrapped.reward_space`` (or ``env.get_wrapper_attr("reward_space")``):
Gymnasium 1.x wrappers do not forward attributes.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, ClassVar

import mujoco
import numpy as np
from gymnasium import spaces
from gymnasium.envs.mujoco.ant_v5 import AntEnv
from gymnasium.envs.mujoco.half_cheetah_v5 import HalfCheetahEnv
from gymnasium.envs.mujoco.hopper_v5 import HopperEnv
from gymnasium.envs.mujoco.swimmer_v5 import SwimmerEnv
from gymnasium.envs.mujoco.walker2d_v5 import Walker2dEnv
from gymnasium.utils import EzPickle

from sb3_prmorl.envs.quiet import quiet_mujoco_compiler

#: D4MORL's reset noise (uniform, or Gaussian for HalfCheetah's velocities, as in v5).
D4MORL_RESET_NOISE = 1e-3


class MOMujocoMixin:
    """
    Turns a Gymnasium MuJoCo v5 env into a vector-reward env; list it first among the base classes.

    Subclasses define ``objective_names`` and the batched ``batch_objectives`` (and, where the episode
    can end early, ``batch_terminated``). All batched functions take arrays with a leading batch axis.
    """

    #: one short name per objective, in reward-vector order
    objective_names: ClassVar[tuple[str, ...]]
    #: True when observations, objectives and termination depend on ``qpos`` / ``qvel`` only, so that
    #: :mod:`sb3_prmorl.rollout` may step many of these envs at once with ``mujoco.rollout``
    state_only: ClassVar[bool] = True
    #: slice of ``qpos`` that the observation keeps (v5 drops the root x, or x and y)
    obs_qpos_start: ClassVar[int] = 1
    #: clip of the velocities in the observation (v5 Hopper and Walker2d), or ``None``
    obs_qvel_clip: ClassVar[float | None] = None

    # Set by the Gymnasium MuJoCo base class.
    model: mujoco.MjModel
    data: mujoco.MjData
    action_space: spaces.Box
    dt: float

    def _init_mo(
        self,
        env_kwargs: dict[str, Any],
        own_kwargs: dict[str, Any],
        solver_warmstart: bool,
        actuator_gear: Sequence[float] | float | None = None,
        actuator_ctrlrange: Sequence[Sequence[float]] | None = None,
    ) -> None:
        """
        Build the v5 env (quietly), then adjust its compiled model and define ``reward_space``.

        :param env_kwargs: arguments of the v5 env
        :param own_kwargs: the subclass's other constructor arguments (recorded for pickling)
        :param solver_warmstart: keep MuJoCo's solver warm start (see the module docstring)
        :param actuator_gear: new actuator gear(s), as PGMORL's model files set them
        :param actuator_ctrlrange: new control ranges, shape ``(nu, 2)``; the action space follows them
        """
        with quiet_mujoco_compiler():
            # The v5 env's constructor: the class after this mixin in the method resolution order.
            super().__init__(**env_kwargs)  # type: ignore[call-arg]
        # The v5 classes record their own positional arguments; record ours so that copies rebuild this class.
        EzPickle.__init__(self, **env_kwargs, **own_kwargs, solver_warmstart=solver_warmstart)  # type: ignore[arg-type]
        if actuator_gear is not None:
            self.model.actuator_gear[:, 0] = np.asarray(actuator_gear, dtype=np.float64)
        if actuator_ctrlrange is not None:
            ctrlrange = np.asarray(actuator_ctrlrange, dtype=np.float64)
            if ctrlrange.shape != (self.model.nu, 2):
                raise ValueError(f"actuator_ctrlrange must have shape ({self.model.nu}, 2), got {ctrlrange.shape}")
            self.model.actuator_ctrlrange[:] = ctrlrange
            self._set_action_space()  # type: ignore[attr-defined]
        self.solver_warmstart = bool(solver_warmstart)
        if not self.solver_warmstart:
            self.model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_WARMSTART)
        self.reward_space = spaces.Box(-np.inf, np.inf, shape=(len(self.objective_names),), dtype=np.float32)

    @property
    def n_objectives(self) -> int:
        """Number of objectives."""
        return len(self.objective_names)

    @property
    def supports_batched_physics(self) -> bool:
        """Whether :mod:`sb3_prmorl.rollout` can step this env with ``mujoco.rollout`` and match it exactly."""
        return self.state_only and not self.solver_warmstart

    # --- batched definitions ------------------------------------------------------------------------------

    def clip_actions(self, actions: np.ndarray) -> np.ndarray:
        """The actions clipped to the action bounds, in float64 (what the objectives see)."""
        return np.clip(np.asarray(actions, dtype=np.float64), self.action_space.low, self.action_space.high)

    def batch_observations(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """
        The v5 observation of each state.

        :param qpos: shape ``(n, nq)``
        :param qvel: shape ``(n, nv)``
        :return: shape ``(n, obs_dim)``, float64
        """
        velocity = qvel if self.obs_qvel_clip is None else np.clip(qvel, -self.obs_qvel_clip, self.obs_qvel_clip)
        return np.concatenate((qpos[:, self.obs_qpos_start :], velocity), axis=1)

    def batch_objectives(
        self,
        x_velocity: np.ndarray,
        qpos: np.ndarray,
        actions: np.ndarray,
        y_velocity: np.ndarray | None = None,
        qvel: np.ndarray | None = None,
    ) -> np.ndarray:
        """
        The objective vector of each transition.

        :param x_velocity: forward velocity of the root over the step, shape ``(n,)``
        :param qpos: positions after the step, shape ``(n, nq)``
        :param actions: the actions applied, shape ``(n, act_dim)`` (clipped here)
        :param y_velocity: sideways velocity (used by Ant), shape ``(n,)``
        :param qvel: velocities after the step, shape ``(n, nv)`` (used where survival counts)
        :return: shape ``(n, n_objectives)``, float32
        """
        raise NotImplementedError

    def batch_terminated(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """
        Whether each state is terminal (default: never).

        :param qpos: shape ``(n, nq)``
        :param qvel: shape ``(n, nv)``
        :return: shape ``(n,)``, bool
        """
        return np.zeros(len(qpos), dtype=bool)

    # --- the Gymnasium interface --------------------------------------------------------------------------

    def step(self, action: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool, bool, dict[str, Any]]:
        """Step the v5 env; return the objective vector as the reward and v5's reward as ``info["scalar_reward"]``."""
        observation, scalar_reward, _, truncated, info = super().step(action)  # type: ignore[misc]
        y_velocity = np.array([info["y_velocity"]]) if "y_velocity" in info else None
        rewards = self.batch_objectives(
            np.array([info["x_velocity"]]),
            self.data.qpos[None],
            np.asarray(action)[None],
            y_velocity,
            self.data.qvel[None],
        )[0]
        terminated = bool(self.batch_terminated(self.data.qpos[None], self.data.qvel[None])[0])
        info["scalar_reward"] = float(scalar_reward)
        return observation, rewards, terminated, truncated, info


def mosb_objectives(
    x_velocity: np.ndarray, actions: np.ndarray, speed_offset: float = 1.0, energy_offset: float = 5.0
) -> np.ndarray:
    """
    The MOSB vector reward ``[vx + speed_offset, energy_offset - sum(a ** 2)]``.

    :param x_velocity: forward velocity per step, shape ``(N,)``
    :param actions: actions, shape ``(N, act_dim)``
    :param speed_offset: added to the velocity
    :param energy_offset: from which the squared action norm is subtracted
    :return: shape ``(N, 2)``, float64
    """
    x_velocity = np.asarray(x_velocity, dtype=np.float64).reshape(-1)
    energy = energy_offset - _energy(np.asarray(actions, dtype=np.float64))
    return np.stack((x_velocity + speed_offset, energy), axis=1)


def _energy(actions: np.ndarray) -> np.ndarray:
    """``sum(a ** 2)`` per row."""
    return np.sum(np.square(actions), axis=1)


# --- D4MORL / PGMORL environments ---------------------------------------------------------------------------


class MOHalfCheetahEnv(MOMujocoMixin, HalfCheetahEnv):
    """
    ``MO-HalfCheetah-v2``: PGMORL's two-objective HalfCheetah (the D4MORL env) on the v5 body.

    Objectives per step, with ``a`` the action clipped to [-1, 1] and ``vx`` the forward velocity:
    ``[min(vx, 4) + 1, 5 - sum(a ** 2)]`` (run, energy). The episode terminates when the pitch
    ``abs(qpos[2])`` reaches ``max_pitch_deg`` (or the state is not finite); registered with 500 steps.

    :param reset_noise_scale: scale of the initial-state noise (D4MORL: 1e-3)
    :param max_pitch_deg: pitch, in degrees, at which the episode terminates
    :param solver_warmstart: keep MuJoCo's solver warm start (see :mod:`sb3_prmorl.envs.mujoco_mo`)
    :param kwargs: further ``HalfCheetah-v5`` arguments
    """

    objective_names = ("run", "energy")

    def __init__(
        self,
        reset_noise_scale: float = D4MORL_RESET_NOISE,
        max_pitch_deg: float = 50.0,
        solver_warmstart: bool = False,
        **kwargs: Any,
    ) -> None:
        self.max_pitch = float(np.deg2rad(max_pitch_deg))
        self._init_mo(
            dict(reset_noise_scale=reset_noise_scale, **kwargs), dict(max_pitch_deg=max_pitch_deg), solver_warmstart
        )

    def batch_objectives(
        self,
        x_velocity: np.ndarray,
        qpos: np.ndarray,
        actions: np.ndarray,
        y_velocity: np.ndarray | None = None,
        qvel: np.ndarray | None = None,
    ) -> np.ndarray:
        actions = self.clip_actions(actions)
        run = np.minimum(x_velocity, 4.0) + 1.0
        energy = 5.0 - _energy(actions)
        return np.stack((run, energy), axis=1).astype(np.float32)

    def batch_terminated(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        # Written as "not healthy" so that a NaN pitch also ends the episode.
        return ~(np.abs(qpos[:, 2]) < self.max_pitch)


class MOSwimmerEnv(MOMujocoMixin, SwimmerEnv):
    """
    ``MO-Swimmer-v2``: PGMORL's two-objective Swimmer (the D4MORL env) on the v5 body, actuator gear 300.

    Objectives per step, with ``a`` the action clipped to [-1, 1]: ``[vx, 0.3 - 0.15 * sum(a ** 2)]``
    (speed, energy). No termination; registered with 500 steps.

    :param reset_noise_scale: scale of the initial-state noise (D4MORL: 1e-3)
    :param actuator_gear: gear of both actuators (PGMORL's model file: 300; v5: 150)
    :param solver_warmstart: keep MuJoCo's solver warm start (see :mod:`sb3_prmorl.envs.mujoco_mo`)
    :param kwargs: further ``Swimmer-v5`` arguments
    """

    objective_names = ("speed", "energy")
    obs_qpos_start = 2

    def __init__(
        self,
        reset_noise_scale: float = D4MORL_RESET_NOISE,
        actuator_gear: float = 300.0,
        solver_warmstart: bool = False,
        **kwargs: Any,
    ) -> None:
        self._init_mo(
            dict(reset_noise_scale=reset_noise_scale, **kwargs),
            dict(actuator_gear=actuator_gear),
            solver_warmstart,
            actuator_gear=actuator_gear,
        )

    def batch_objectives(
        self,
        x_velocity: np.ndarray,
        qpos: np.ndarray,
        actions: np.ndarray,
        y_velocity: np.ndarray | None = None,
        qvel: np.ndarray | None = None,
    ) -> np.ndarray:
        actions = self.clip_actions(actions)
        return np.stack((x_velocity, 0.3 - 0.15 * _energy(actions)), axis=1).astype(np.float32)


class MOHopperEnv(MOMujocoMixin, HopperEnv):
    """
    ``MO-Hopper-v2``: PGMORL's two-objective Hopper (the D4MORL env), an approximation on the v5 body.

    As in PGMORL, the control ranges are ``[-2, 2], [-2, 2], [-4, 4]`` with gears 200, 200, 300 and one
    step is 5 physics steps (dt = 0.01); with ``a`` the action clipped to those ranges,
    ``c = 1 - 2e-4 * sum(a ** 2)``, ``z`` the torso height and ``z0`` its initial value, the objectives are
    ``[1.5 * vx + c, 12 * (z - z0) + c]`` (run, jump). The episode terminates unless ``z > 0.4`` and the
    torso and joint angles ``qpos[2:6]`` all stay within 90 degrees; registered with 500 steps.
    The rest of the body (masses, damping, contacts) is v5's, so returns are not those of the original
    mujoco-py env.

    :param reset_noise_scale: scale of the initial-state noise (D4MORL: 1e-3)
    :param frame_skip: physics steps per env step (PGMORL: 5; v5: 4)
    :param solver_warmstart: keep MuJoCo's solver warm start (see :mod:`sb3_prmorl.envs.mujoco_mo`)
    :param kwargs: further ``Hopper-v5`` arguments
    """

    objective_names = ("run", "jump")
    obs_qvel_clip = 10.0

    def __init__(
        self,
        reset_noise_scale: float = D4MORL_RESET_NOISE,
        frame_skip: int = 5,
        solver_warmstart: bool = False,
        **kwargs: Any,
    ) -> None:
        self._init_mo(
            dict(reset_noise_scale=reset_noise_scale, frame_skip=frame_skip, **kwargs),
            {},
            solver_warmstart,
            actuator_gear=[200.0, 200.0, 300.0],
            actuator_ctrlrange=[[-2.0, 2.0], [-2.0, 2.0], [-4.0, 4.0]],
        )
        self.max_angle = float(np.deg2rad(90.0))

    def batch_objectives(
        self,
        x_velocity: np.ndarray,
        qpos: np.ndarray,
        actions: np.ndarray,
        y_velocity: np.ndarray | None = None,
        qvel: np.ndarray | None = None,
    ) -> np.ndarray:
        actions = self.clip_actions(actions)
        others = 1.0 - 2e-4 * _energy(actions)
        run = 1.5 * x_velocity + others
        jump = 12.0 * (qpos[:, 1] - self.init_qpos[1]) + others
        return np.stack((run, jump), axis=1).astype(np.float32)

    def batch_terminated(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        healthy = (qpos[:, 1] > 0.4) & np.all(np.abs(qpos[:, 2:6]) < self.max_angle, axis=1)
        return ~healthy


class MOAntEnv(MOMujocoMixin, AntEnv):
    """
    ``MO-Ant-v2``: PGMORL's two-objective Ant on the v5 body, actuator gear 100, no contact forces in the
    observation (27 dimensions).

    Objectives per step, with ``a`` the action clipped to [-1, 1] and ``(vx, vy)`` the velocity of the
    torso (v5's ``info["x_velocity"]``, ``info["y_velocity"]``): ``[vx + 1 - 0.5 * sum(a ** 2),
    vy + 1 - 0.5 * sum(a ** 2)]``. The episode terminates only on a non-finite state; registered with
    500 steps. The torso velocity comes from body positions, not from ``qpos``, so this env is stepped
    through Gymnasium only.

    :param reset_noise_scale: scale of the initial-state noise (D4MORL: 1e-3)
    :param actuator_gear: gear of every actuator (PGMORL's model file: 100; v5: 150)
    :param solver_warmstart: keep MuJoCo's solver warm start; on by default here, unlike the envs that the
        batched backend steps (see :mod:`sb3_prmorl.envs.mujoco_mo`)
    :param kwargs: further ``Ant-v5`` arguments
    """

    objective_names = ("x_speed", "y_speed")
    state_only = False
    obs_qpos_start = 2

    def __init__(
        self,
        reset_noise_scale: float = D4MORL_RESET_NOISE,
        actuator_gear: float = 100.0,
        solver_warmstart: bool = True,
        **kwargs: Any,
    ) -> None:
        kwargs.setdefault("include_cfrc_ext_in_observation", False)
        kwargs.setdefault("terminate_when_unhealthy", False)
        self._init_mo(
            dict(reset_noise_scale=reset_noise_scale, **kwargs),
            dict(actuator_gear=actuator_gear),
            solver_warmstart,
            actuator_gear=actuator_gear,
        )

    def batch_objectives(
        self,
        x_velocity: np.ndarray,
        qpos: np.ndarray,
        actions: np.ndarray,
        y_velocity: np.ndarray | None = None,
        qvel: np.ndarray | None = None,
    ) -> np.ndarray:
        if y_velocity is None:
            raise ValueError("MO-Ant-v2 objectives need y_velocity")
        actions = self.clip_actions(actions)
        others = 1.0 - 0.5 * _energy(actions)
        return np.stack((x_velocity + others, y_velocity + others), axis=1).astype(np.float32)

    def batch_terminated(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        return ~(np.isfinite(qpos).all(axis=1) & np.isfinite(qvel).all(axis=1))


# --- single-preference (MOSB-style) environments ------------------------------------------------------------


class _MOSBMixin(MOMujocoMixin):
    """The unmodified v5 env with the objectives ``[vx + 1, 5 - sum(a ** 2)]`` (single-preference, MOSB-style)."""

    objective_names = ("run", "energy")

    def __init__(self, solver_warmstart: bool = False, **kwargs: Any) -> None:
        self._init_mo(kwargs, {}, solver_warmstart)

    def batch_objectives(
        self,
        x_velocity: np.ndarray,
        qpos: np.ndarray,
        actions: np.ndarray,
        y_velocity: np.ndarray | None = None,
        qvel: np.ndarray | None = None,
    ) -> np.ndarray:
        return mosb_objectives(x_velocity, self.clip_actions(actions)).astype(np.float32)


class MOSBHalfCheetahEnv(_MOSBMixin, HalfCheetahEnv):
    """
    ``MOSB-HalfCheetah-v5``: the unmodified ``HalfCheetah-v5`` with objectives ``[vx + 1, 5 - sum(a ** 2)]``
    (run, energy), ``a`` clipped to [-1, 1]; v5's reset noise, no termination, 1000 steps. This is the
    setting of single-preference (MOSB-style) benchmarks built on the standard D4RL-like envs.

    :param solver_warmstart: keep MuJoCo's solver warm start (see :mod:`sb3_prmorl.envs.mujoco_mo`)
    :param kwargs: further ``HalfCheetah-v5`` arguments
    """


class MOSBHopperEnv(_MOSBMixin, HopperEnv):
    """
    ``MOSB-Hopper-v5``: the unmodified ``Hopper-v5`` with objectives ``[vx + 1, 5 - sum(a ** 2)]``
    (run, energy), ``a`` clipped to [-1, 1]; v5's reset noise and termination (healthy state, height and
    angle ranges), 1000 steps.

    :param solver_warmstart: keep MuJoCo's solver warm start (see :mod:`sb3_prmorl.envs.mujoco_mo`)
    :param kwargs: further ``Hopper-v5`` arguments
    """

    obs_qvel_clip = 10.0

    def batch_healthy(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        """v5's ``is_healthy`` of each state, batched."""
        low, high = self._healthy_state_range
        state = np.concatenate((qpos, qvel), axis=1)[:, 2:]
        healthy_state = np.all((low < state) & (state < high), axis=1)
        z_low, z_high = self._healthy_z_range
        angle_low, angle_high = self._healthy_angle_range
        z, angle = qpos[:, 1], qpos[:, 2]
        return healthy_state & (z_low < z) & (z < z_high) & (angle_low < angle) & (angle < angle_high)

    def batch_terminated(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        healthy = self.batch_healthy(qpos, qvel)
        return ~healthy if self._terminate_when_unhealthy else np.zeros(len(qpos), dtype=bool)


class MOHopper3ObjEnv(MOSBHopperEnv):
    """
    ``MO-Hopper-3obj-v5``: the unmodified ``Hopper-v5`` with mo-gymnasium's three objectives (``mo-hopper-v5``):
    ``[vx + h, 10 * (z - z0) + h, -sum(a ** 2) + h]`` (run, jump, energy), with ``z - z0`` the torso height above
    its initial value, ``h`` v5's survival reward (1 while healthy, else 0) and ``a`` the action clipped to
    [-1, 1] (mo-gymnasium squares the unclipped action; the two agree on actions within the bounds). v5's
    reset noise and termination, 1000 steps. D4MORL's Hopper-3obj (PGMORL's ``MO-Hopper-v3``) weighs the
    objectives differently and runs on the v2 body; this env is the one that can be checked against a maintained
    implementation (``benchmarks/check_envs_vs_mo_gymnasium.py``).

    :param solver_warmstart: keep MuJoCo's solver warm start (see :mod:`sb3_prmorl.envs.mujoco_mo`)
    :param kwargs: further ``Hopper-v5`` arguments
    """

    objective_names = ("run", "jump", "energy")

    def batch_objectives(
        self,
        x_velocity: np.ndarray,
        qpos: np.ndarray,
        actions: np.ndarray,
        y_velocity: np.ndarray | None = None,
        qvel: np.ndarray | None = None,
    ) -> np.ndarray:
        if qvel is None:
            raise ValueError("MO-Hopper-3obj-v5's objectives need qvel (the survival reward depends on it)")
        survive = self.batch_healthy(qpos, qvel).astype(np.float64) * self._healthy_reward
        run = x_velocity + survive
        jump = 10.0 * (qpos[:, 1] - self.init_qpos[1]) + survive
        energy = -_energy(self.clip_actions(actions)) + survive
        return np.stack((run, jump, energy), axis=1).astype(np.float32)


class MOSBWalker2dEnv(_MOSBMixin, Walker2dEnv):
    """
    ``MOSB-Walker2d-v5``: the unmodified ``Walker2d-v5`` with objectives ``[vx + 1, 5 - sum(a ** 2)]``
    (run, energy), ``a`` clipped to [-1, 1]; v5's reset noise and termination (height and angle ranges),
    1000 steps.

    :param solver_warmstart: keep MuJoCo's solver warm start (see :mod:`sb3_prmorl.envs.mujoco_mo`)
    :param kwargs: further ``Walker2d-v5`` arguments
    """

    obs_qvel_clip = 10.0

    def batch_terminated(self, qpos: np.ndarray, qvel: np.ndarray) -> np.ndarray:
        z_low, z_high = self._healthy_z_range
        angle_low, angle_high = self._healthy_angle_range
        z, angle = qpos[:, 1], qpos[:, 2]
        healthy = (z_low < z) & (z < z_high) & (angle_low < angle) & (angle < angle_high)
        return ~healthy if self._terminate_when_unhealthy else np.zeros(len(qpos), dtype=bool)


class MOWalker2dEnv(MOSBWalker2dEnv):
    """
    ``MO-Walker2d-v2``: PGMORL's two-objective Walker2d (the D4MORL env), an approximation on v5.

    Uses the v2-era model file ``walker2d.xml`` that v5 still ships (left foot friction 1.9, as in PGMORL)
    and D4MORL's reset noise. Objectives per step, with ``a`` the action clipped to [-1, 1]:
    ``[vx + 1, 5 - sum(a ** 2)]`` (run, energy). The episode terminates unless ``0.8 < z < 2`` and the
    torso angle lies in (-1, 1), PGMORL's rule and v5's; registered with 500 steps.

    :param reset_noise_scale: scale of the initial-state noise (D4MORL: 1e-3)
    :param xml_file: the model file (``"walker2d_v5.xml"`` gives v5's symmetric feet)
    :param solver_warmstart: keep MuJoCo's solver warm start (see :mod:`sb3_prmorl.envs.mujoco_mo`)
    :param kwargs: further ``Walker2d-v5`` arguments
    """

    def __init__(
        self,
        reset_noise_scale: float = D4MORL_RESET_NOISE,
        xml_file: str = "walker2d.xml",
        solver_warmstart: bool = False,
        **kwargs: Any,
    ) -> None:
        super().__init__(
            solver_warmstart=solver_warmstart, reset_noise_scale=reset_noise_scale, xml_file=xml_file, **kwargs
        )
