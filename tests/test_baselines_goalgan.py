"""GoalGAN (Florensa et al. 2018): GOID labels, the replay collection, the LSGAN moving its goals
toward the labelled ones on a toy 2-D distribution, and the proposer's rounds."""

from __future__ import annotations

import numpy as np
import pytest

from gsrl.baselines._buffer import array_source
from gsrl.baselines.goalgan import LSGAN, GoalCollection, GoalGANProposer, goid_labels


def test_goid_labels_are_the_inclusive_band() -> None:
    rates = np.array([0.0, 0.05, 0.1, 1 / 3, 0.5, 0.9, 0.95, 1.0])
    assert goid_labels(rates).tolist() == [0, 0, 1, 1, 1, 1, 0, 0]
    assert goid_labels(rates, r_min=0.3, r_max=0.6).tolist() == [0, 0, 0, 1, 1, 0, 0, 0]


def test_collection_keeps_goals_apart() -> None:
    c = GoalCollection(eps=0.5)
    assert c.add(np.array([[0.0, 0.0], [0.3, 0.0], [1.0, 0.0]])) == 2  # (0.3, 0) is too close
    assert c.add(np.zeros((0, 2))) == 0
    assert len(c) == 2
    sample = c.sample(50, np.random.default_rng(0))
    assert sample.shape == (50, 2)
    assert {tuple(g) for g in sample.tolist()} == {(0.0, 0.0), (1.0, 0.0)}


def test_generator_moves_toward_the_labelled_goals() -> None:
    # GOID goals around (0.5, 0.5), non-GOID ones around (-0.5, -0.5) (in the GAN's [-1, 1])
    rng = np.random.default_rng(0)
    good = rng.normal([0.5, 0.5], 0.05, size=(30, 2))
    bad = rng.normal([-0.5, -0.5], 0.05, size=(30, 2))
    goals = np.concatenate([good, bad])
    labels = np.concatenate([np.ones(30), np.zeros(30)])
    gan = LSGAN(2, noise_size=4, generator_layers=(32, 32), discriminator_layers=(32, 32),
                lr=2e-3, batch_size=64, seed=0)

    def distances() -> tuple[float, float]:
        s = gan.sample(500)
        return (float(np.linalg.norm(s - [0.5, 0.5], axis=1).mean()),
                float(np.linalg.norm(s - [-0.5, -0.5], axis=1).mean()))

    to_good_before, _ = distances()
    gan.train(goals, labels, outer_iters=20, discriminator_iters=20, generator_iters=10)
    to_good, to_bad = distances()
    assert to_good < 0.5 * to_good_before
    assert to_good < 0.3 < to_bad


class _Gan(LSGAN):
    """An LSGAN that records its training data instead of training (fast, inspectable)."""

    def __init__(self) -> None:
        super().__init__(2, generator_layers=(4,), discriminator_layers=(4,), seed=0)
        self.calls: list[tuple[np.ndarray, np.ndarray]] = []

    def train(self, goals: np.ndarray, labels: np.ndarray, outer_iters: int = 5,
              discriminator_iters: int = 200, generator_iters: int = 5) -> tuple[float, float]:
        self.calls.append((np.array(goals), np.array(labels)))
        return 0.0, 0.0


def test_proposer_rounds_label_goals_from_training_episodes() -> None:
    gan = _Gan()
    proposer = GoalGANProposer([0, 0], [10, 10], gan, new_goals=2, old_goals=1, attempts=3,
                               goal_noise=0.0, collection_eps=0.1, seed=0)
    obs = {"observation": np.zeros(2), "achieved_goal": np.zeros(2),
           "desired_goal": np.array([9.0, 9.0])}
    assert proposer.propose(obs) == pytest.approx([9.0, 9.0])  # no stored states yet
    ags = np.array([[1.0, 1.0], [2.0, 2.0]])
    proposer.set_state_source(array_source(ags, ags))
    goals = [proposer.propose(obs)]
    # pretraining on the warm-up achieved goals, all labelled good, in the GAN's [-1, 1]
    assert len(gan.calls) == 1 and gan.calls[0][1].tolist() == [1.0] * len(gan.calls[0][1])
    assert np.all(np.isin(gan.calls[0][0], [-0.8, -0.6]))
    # first round: 3 generated goals (nothing to replay yet), round-robin, 3 attempts each
    outcomes = {0: [1, 0, 0], 1: [1, 1, 1], 2: [0, 0, 0]}   # rates 1/3, 1, 0
    proposer.episode_end({"is_success": outcomes[0][0]})
    for e in range(1, 9):
        goals.append(proposer.propose(obs))
        proposer.episode_end({"is_success": outcomes[e % 3][e // 3]})
    assert all(np.array_equal(goals[e], goals[e % 3]) for e in range(9))
    assert np.all((np.asarray(goals) >= 0) & (np.asarray(goals) <= 10))
    proposer.propose(obs)  # the round is over: label, train, replay, start the next round
    unit, labels = gan.calls[1]
    assert labels.tolist() == [1, 0, 0]
    assert np.allclose(proposer.from_unit(unit), np.asarray(goals[:3]))
    assert len(proposer.collection) == 1
    assert np.allclose(proposer.collection.goals[0], goals[0])
    assert proposer.stats["goal/goid_fraction"] == pytest.approx(1 / 3)
    # second round: 2 new + 1 replayed GOID goal, the replayed one last
    assert len(proposer.goals) == 3 and np.allclose(proposer.goals[-1], goals[0])


def test_grid_goals_are_cells_inside_the_bounds() -> None:
    proposer = GoalGANProposer([0, 0], [14, 14], _Gan(), new_goals=20, old_goals=0,
                               goal_noise=3.0, round_goals=True, seed=1)
    ags = np.array([[1.0, 1.0]])
    proposer.set_state_source(array_source(ags, ags))
    obs = {"observation": np.zeros(2), "achieved_goal": np.zeros(2),
           "desired_goal": np.array([2.0, 12.0])}
    proposer.propose(obs)
    assert np.array_equal(proposer.goals, np.rint(proposer.goals))
    assert proposer.goals.min() >= 0 and proposer.goals.max() <= 14
