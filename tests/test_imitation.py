"""imitation: goal-conditioned behaviour cloning of HER's relabelled rows in the actor loss, with
or without the Q-filter."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch as th

from gsrl.agent import make_agent
from gsrl.config import ConfigError, TrainConfig
from gsrl.sb3.her_update import imitation_term
from tiny_runs import tiny_her_run

PI = [[0.0, 0.0], [1.0, 0.0], [0.5, 0.5]]
STORED = [[1.0, 0.0], [1.0, 0.0], [0.0, 0.0]]
RELABELLED = [[False], [True], [True]]


def test_the_term_by_hand() -> None:
    """Squared distances 1, 0, 0.5; rows 2 and 3 relabelled: (0 + 0.5) / 2, times the weight;
    the first row, not relabelled, counts for nothing however far from its action."""
    pi = th.tensor(PI, requires_grad=True)
    loss, kept = imitation_term(pi, th.tensor(STORED), th.tensor(RELABELLED), None, None, 2.0)
    assert loss.item() == pytest.approx(2.0 * 0.25)
    assert float(kept) == 1.0
    loss.backward()
    # d/d pi of w * ||pi - a||^2 / n = 2 w (pi - a) / n on kept rows, 0 elsewhere
    assert pi.grad is not None
    np.testing.assert_allclose(pi.grad.numpy(), [[0, 0], [0, 0], [1.0, 1.0]])


def test_the_q_filter_by_hand() -> None:
    """The Q-filter keeps a relabelled row only where Q(s, a) > Q(s, pi(s))."""
    pi, stored, relabelled = th.tensor(PI), th.tensor(STORED), th.tensor(RELABELLED)
    q_pi = th.tensor([[0.0], [0.0], [0.0]])
    loss, kept = imitation_term(pi, stored, relabelled, q_pi, th.tensor([[1.0], [1.0], [-1.0]]),
                                1.0)
    assert float(loss) == 0.0 and float(kept) == 0.5     # row 2 kept, at distance 0
    loss, kept = imitation_term(pi, stored, relabelled, q_pi, th.tensor([[1.0], [-1.0], [1.0]]),
                                1.0)
    assert float(loss) == pytest.approx(0.25) and float(kept) == 0.5   # row 3: 0.5 / 2
    loss, kept = imitation_term(pi, stored, th.zeros(3, 1, dtype=th.bool), None, None, 1.0)
    assert float(loss) == 0.0 and float(kept) == 0.0     # nothing relabelled: nothing cloned


def _random_agent(**keys: object):  # type: ignore[no-untyped-def]
    config = TrainConfig(algo="her", learning_starts=10_000, buffer_size=5_000,
                         net_arch=(16, 16), progress_bar=False, threads=1,
                         **keys)  # type: ignore[arg-type]
    agent = make_agent("PointMaze-U", config)
    agent.model.learn(600)   # three episodes of random actions (before learning_starts)
    return agent


def test_the_relabelled_rows_of_a_batch_have_goals_from_their_episodes_future() -> None:
    """The batch's ``relabelled`` rows are HER's: their goal is the next achieved goal of a step
    at or after theirs in the same episode; the other rows keep the stored goal."""
    agent = _random_agent()
    buffer = agent.model.replay_buffer
    rng = np.random.default_rng(0)
    batch = rng.integers(0, 600, size=64)
    data = buffer.samples_at(batch, np.zeros_like(batch))
    mask = data.relabelled.numpy().reshape(-1)
    n_virtual = int(buffer.her_ratio * 64)
    assert mask.tolist() == [False] * (64 - n_virtual) + [True] * n_virtual
    goals = data.observations["desired_goal"].numpy()
    order = np.concatenate([batch[n_virtual:], batch[:n_virtual]])   # real rows first
    reached = buffer.next_observations["achieved_goal"][:, 0]
    for row, b in enumerate(order):
        if not mask[row]:
            np.testing.assert_array_equal(goals[row], buffer.observations["desired_goal"][b, 0])
            continue
        start, length = int(buffer.ep_start[b, 0]), int(buffer.ep_length[b, 0])
        future = reached[b:start + length]
        assert np.any(np.all(np.isclose(future, goals[row]), axis=1)), row


def _clone_error(agent) -> float:  # type: ignore[no-untyped-def]
    """Mean squared distance of the actor's action to the stored one over relabelled rows."""
    np.random.seed(7)  # noqa: NPY002 - SB3's sampling uses numpy's global generator
    data = agent.model.replay_buffer.sample(512)
    policy = agent.model.policy
    with th.no_grad():
        pi = policy.actor(data.observations)
    mask = data.relabelled.reshape(-1)
    return float((pi - data.actions).pow(2).sum(dim=1)[mask].mean())


def test_imitation_pulls_the_actor_towards_the_stored_actions() -> None:
    """The same updates on the same replay, with and without the term: with it the actor's
    actions on relabelled rows end closer to the stored ones (the critic-only actor has no
    reason to copy random actions)."""
    errors = {}
    threads = th.get_num_threads()
    th.set_num_threads(1)   # make_agent leaves torch's threads alone (train() sets them)
    try:
        for weight in (0.0, 10.0):
            agent = _random_agent(imitation=weight, imitation_filter="none", seed=3)
            agent.model.train(gradient_steps=200, batch_size=64)
            errors[weight] = _clone_error(agent)
    finally:
        th.set_num_threads(threads)
    assert errors[10.0] < 0.75 * errors[0.0], errors


def test_runs_log_the_share_imitated(tmp_path: Path) -> None:
    """Without the filter every relabelled row is cloned (share 1); with it a share in [0, 1];
    the actor's losses differ from a run without the term; no key, no log."""
    def col(rows: list[dict[str, str]], key: str) -> list[float]:
        return [float(r[key]) for r in rows if r.get(key)]

    off = tiny_her_run(tmp_path, "off")
    every = tiny_her_run(tmp_path, "every", imitation=1.0, imitation_filter="none")
    filtered = tiny_her_run(tmp_path, "filtered", imitation=1.0)
    assert col(every, "train/imitation_kept") and set(col(every, "train/imitation_kept")) == {1.0}
    kept = col(filtered, "train/imitation_kept")
    assert kept and all(0.0 <= k <= 1.0 for k in kept)
    assert not col(off, "train/imitation_kept")
    assert col(every, "train/actor_loss") != col(off, "train/actor_loss")


def test_imitation_needs_an_actor_critic_with_hers_update() -> None:
    with pytest.raises(ConfigError, match=r"imitation=1\.0 needs backbone ddpg or td3"):
        make_agent("PointMaze-U", TrainConfig(algo="her", imitation=1.0, backbone="sac"))
