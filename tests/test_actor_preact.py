"""``action_preact_l2``: the L2 penalty on the DDPG actor's pre-tanh outputs."""

from __future__ import annotations

import pytest
import torch as th

from gsrl.config import TrainConfig, apply_overrides
from gsrl.sb3.her_update import actor_outputs, collapsed, preact_penalty
from gsrl.train import build_agent


def _model(weight: float, margin: float = 0.0,  # type: ignore[no-untyped-def]
           when: str = "always", lr: float = 0.01):
    config = apply_overrides(TrainConfig(), {
        "algo": "her", "learning_starts": 200, "batch_size": 32, "net_arch": [32, 32],
        "gradient_steps": 2, "progress_bar": False, "threads": 1, "normalize": False,
        "target_clip": False, "action_l2": 0.0, "action_preact_l2": weight,
        "action_preact_margin": margin, "action_preact_when": when,
        "learning_rate": lr, "seed": 0}).validate()
    return build_agent(config).model


def test_the_penalty_is_the_mean_square_of_the_pre_activations() -> None:
    u = th.tensor([[1.0, -2.0], [3.0, 0.0]])
    assert float(preact_penalty(u, 0.5)) == pytest.approx(0.5 * (1 + 4 + 9 + 0) / 4)
    mu = th.nn.Sequential(th.nn.Linear(3, 2), th.nn.Tanh())
    x = th.randn(5, 3)
    pi, pre = actor_outputs(mu, x)
    assert pre is not None
    th.testing.assert_close(pi, mu(x))
    th.testing.assert_close(pre, mu[0](x))
    assert actor_outputs(th.nn.Sequential(th.nn.Linear(3, 2)), x)[1] is None


def test_the_margin_penalises_only_the_excess_magnitude() -> None:
    u = th.tensor([[1.0, -2.5], [3.0, 0.0]])
    # margin 2: excesses 0, 0.5, 1, 0
    assert float(preact_penalty(u, 0.5, margin=2.0)) == pytest.approx(0.5 * (0.25 + 1) / 4)
    assert float(preact_penalty(u, 0.5, margin=0.0)) == pytest.approx(0.5 * (1 + 6.25 + 9) / 4)
    assert float(preact_penalty(u, 0.5, margin=5.0)) == 0.0
    grad_in = u.clone().requires_grad_(True)
    preact_penalty(grad_in, 1.0, margin=2.0).backward()
    assert grad_in.grad is not None
    # d/du mean(max(|u| - 2, 0)^2) = 2 * sign(u) * excess / 4
    th.testing.assert_close(grad_in.grad, th.tensor([[0.0, -0.25], [0.5, 0.0]]))


def _saturated_then_trained(weight: float, margin: float = 0.0, when: str = "always") -> float:
    """Mean ``|u|`` of an actor whose last layer's bias was set to 20 (tanh saturated in every
    state), after 50 gradient steps (Adam 0.01)."""
    model = _model(weight, margin, when)
    model.learn(400)
    with th.no_grad():
        model.actor.mu[-2].bias.fill_(20.0)
    batch = model.replay_buffer.sample(256, env=None).observations
    x = model.critic.extract_features(batch, model.critic.features_extractor)
    model.train(50, 32)
    with th.no_grad():
        return float(model.actor.mu[:-1](x).abs().mean())


def test_a_saturated_actor_recovers_only_with_the_penalty() -> None:
    """Without the penalty no gradient comes through the saturated tanh and the
    pre-activations stay at ~20; with weight 1 they come below 5."""
    assert _saturated_then_trained(0.0) > 15.0
    assert _saturated_then_trained(1.0) < 5.0


def test_with_a_margin_a_saturated_actor_comes_back_towards_the_margin() -> None:
    """With margin 2 the penalty pulls the saturated actor back towards ``|u| = 2``, where
    tanh has a gradient again."""
    assert _saturated_then_trained(1.0, margin=2.0) < 7.0


def test_a_collapsed_batch_is_one_saturated_action_whatever_the_state() -> None:
    one_corner = th.tensor([[0.99, -0.97], [0.98, -0.99], [0.97, -0.98]])
    assert float(collapsed(one_corner)) == 1.0
    # saturated, but each state its own corner (a healthy bang-bang actor): std ~1
    corners = th.tensor([[0.99, -0.97], [-0.98, 0.99], [0.97, 0.98], [-0.99, -0.99]])
    assert float(collapsed(corners)) == 0.0
    # the same action everywhere, but not saturated (a fresh actor near 0): mean |a| 0.05
    assert float(collapsed(th.full((4, 2), 0.05))) == 0.0
    # mean |a| 0.89 is not above 0.9
    assert float(collapsed(th.full((4, 2), 0.89))) == 0.0
    assert float(collapsed(th.full((4, 2), -0.91))) == 1.0


def test_the_collapsed_gate_penalises_a_collapsed_actor_and_leaves_a_healthy_one_alone(
) -> None:
    """With action_preact_when=collapsed the saturated actor (bias 20: one corner action
    everywhere) recovers as with the penalty always on; a healthy actor's updates are those
    without any penalty, to the last parameter."""
    assert _saturated_then_trained(1.0, when="collapsed") < 5.0

    def trained(weight: float, when: str) -> tuple[list[th.Tensor], float | None]:
        model = _model(weight, when=when, lr=1e-3)
        model.learn(400)
        model.train(20, 32)
        return ([p.detach().clone() for p in model.actor.parameters()],
                model.logger.name_to_value.get("train/preact_on"))

    gated, share = trained(1.0, "collapsed")
    plain, none = trained(0.0, "always")
    assert share == 0.0 and none is None       # logged with the gate only: never on here
    for a, b in zip(gated, plain, strict=True):
        th.testing.assert_close(a, b, rtol=0, atol=0)
