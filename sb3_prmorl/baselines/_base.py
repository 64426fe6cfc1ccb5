"""The acting path shared by the baselines: one network call on ``[state_norm, w, ...]`` for a whole batch."""

from __future__ import annotations

import numpy as np
import torch as th

from sb3_prmorl.offline import OfflineMOAlgorithm
from sb3_prmorl.policies import PRMORLPolicy


class PreferenceConditionedBaseline(OfflineMOAlgorithm):
    """
    A baseline whose policy acts on ``[normalised state, w]`` (no behaviour-cloning weight); subclasses may add
    inputs by overriding :meth:`_acting_conditions`. The arguments are those of
    :class:`~sb3_prmorl.offline.OfflineMOAlgorithm`.
    """

    policy: PRMORLPolicy

    def _acting_conditions(self, observations: th.Tensor, preferences: th.Tensor) -> th.Tensor:
        """The policy input for raw observations and preferences, both tensors on the model's device."""
        return th.cat((self.policy.normalize_observation(observations), preferences), dim=1)

    def predict_batch(
        self,
        observations: np.ndarray,
        preferences: np.ndarray,
        bc_weights: np.ndarray | None = None,
        deterministic: bool = True,
    ) -> np.ndarray:
        """
        Actions for a batch, without checks: one network call for the whole batch.

        :param observations: raw observations, shape ``(batch, obs_dim)``
        :param preferences: simplex rows, shape ``(batch, n_objectives)``
        :param bc_weights: ignored (the baselines have no behaviour-cloning weight); accepted so that one
            evaluation loop serves every method
        :param deterministic: act deterministically
        :return: actions in the env's bounds, shape ``(batch, act_dim)``
        """
        self.policy.set_training_mode(False)
        with th.no_grad():
            obs = th.as_tensor(np.asarray(observations, dtype=np.float32), device=self.device)
            prefs = th.as_tensor(np.asarray(preferences, dtype=np.float32), device=self.device)
            conditions = self._acting_conditions(obs, prefs)
            actions = self.policy.act(conditions, prefs, deterministic=deterministic).cpu().numpy()
        return self.policy.unscale_action(actions)
