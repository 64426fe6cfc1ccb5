"""The paper's settings (Lin et al., AAMAS 2024, and its authors' code) where this library's defaults differ.

The README's "Where this differs" gives the measurement behind each departure.
"""

from __future__ import annotations

from typing import Any

#: The paper's form of the training, the same for every regulariser and dataset:
#: ``PRMORL(policy, env, dataset=..., **PAPER_SETTINGS)``. :func:`paper_settings` adds the per-dataset ones.
PAPER_SETTINGS: dict[str, Any] = {
    "preference_input": "augmented",  # the networks see w_hat = ((1 - w_bc) w, w_bc)
    "learning_rate": 3e-4,
    "lr_decay_steps": 1_000_000,  # cosine decay over the paper's 1e6 gradient steps
    "policy_delay": 2,
    "act_within_data_preferences": False,  # the paper acts at the preference given
    "lambda_from": "critic",  # lambda = 1 / mean |w . Q|, TD3+BC's normalisation
}

#: eta of the paper on D4MORL data, per regulariser (the authors' code).
D4MORL_BC_SCALE: dict[str, float] = {"MSEPolicy": 50.0, "CVAEPolicy": 200.0, "DiffusionPolicy": 100.0}

#: eta of the paper on single-preference (MOSB) data, per env (the same for every regulariser).
MOSB_BC_SCALE: dict[str, float] = {"MOSB-HalfCheetah-v5": 0.01, "MOSB-Hopper-v5": 0.5, "MOSB-Walker2d-v5": 0.5}

#: The data kinds :func:`paper_settings` knows.
PAPER_DATA = ("d4morl-amateur", "d4morl-expert", *(f"mosb:{env_id}" for env_id in MOSB_BC_SCALE))


def paper_settings(policy: str, data: str) -> dict[str, Any]:
    """
    Every setting of the paper for one regulariser and kind of data: :data:`PAPER_SETTINGS`, the PrefID
    threshold theta (0 on D4MORL except the Diffusion regulariser on amateur data, 1 on single-preference data)
    and eta (``bc_scale``).

    :param policy: ``"MSEPolicy"``, ``"CVAEPolicy"`` or ``"DiffusionPolicy"``
    :param data: one of :data:`PAPER_DATA`: ``"d4morl-amateur"``, ``"d4morl-expert"`` or ``"mosb:<env id>"``
    :return: keyword arguments of :class:`~sb3_prmorl.PRMORL`
    :raises ValueError: for an unknown policy or kind of data
    """
    if policy not in D4MORL_BC_SCALE:
        raise ValueError(f"the paper has no settings for policy {policy!r}; it has {list(D4MORL_BC_SCALE)}")
    if data not in PAPER_DATA:
        raise ValueError(f"the paper has no settings for data {data!r}; it has {list(PAPER_DATA)}")
    if data.startswith("mosb:"):
        theta, bc_scale = 1.0, MOSB_BC_SCALE[data.removeprefix("mosb:")]
    else:
        theta = 1.0 if policy == "DiffusionPolicy" and data == "d4morl-amateur" else 0.0
        bc_scale = D4MORL_BC_SCALE[policy]
    return {**PAPER_SETTINGS, "theta": theta, "bc_scale": bc_scale}
