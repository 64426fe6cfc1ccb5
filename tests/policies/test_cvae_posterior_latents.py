"""The CVAE actor's behaviour-cloning loss decodes posterior latents, clipped to the acting box when asked."""

import pytest
import torch as th

from sb3_prmorl.policies import CVAEActor


def _decoded_latents(actor: CVAEActor, monkeypatch: pytest.MonkeyPatch) -> th.Tensor:
    seen = []
    original = actor.decode

    def recording(condition, latent):
        seen.append(latent)
        return original(condition, latent)

    monkeypatch.setattr(actor, "decode", recording)
    th.manual_seed(0)
    actor.bc_loss(th.randn(512, 5), th.rand(512, 3) * 2 - 1)
    return seen[0]


@pytest.mark.parametrize("clip", [False, True])
def test_bc_loss_latents(monkeypatch, clip):
    actor = CVAEActor(5, 3, net_arch=(16,), clip_posterior_latents=clip)
    latents = _decoded_latents(actor, monkeypatch)
    # An untrained encoder's posterior is about N(0, I): beyond the acting box unless clipped to it.
    if clip:
        assert latents.abs().max() <= actor.latent_clip
    else:
        assert latents.abs().max() > 2 * actor.latent_clip


def test_the_option_is_off_by_default_as_in_the_paper():
    assert CVAEActor(5, 3, net_arch=(16,)).clip_posterior_latents is False
