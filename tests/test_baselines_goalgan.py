"""GoalGAN (Florensa et al. 2018): GOID labels, the replay collection, the LSGAN moving its goals
toward the labelled ones on a toy 2-D distribution, and the proposer's rounds."""

from __future__ import annotations

import numpy as np
import pytest

from gsrl import state
from gsrl.baselines._buffer import array_source
from gsrl.baselines.goalgan import (
    LSGAN,
    GoalCollection,
    GoalGANProposer,
    goid_labels,
    reached,
    round_stats,
)


def test_goid_labels_are_the_inclusive_band() -> None:
    rates = np.array([0.0, 0.05, 0.1, 1 / 3, 0.5, 0.9, 0.95, 1.0])
    assert goid_labels(rates).tolist() == [0, 0, 1, 1, 1, 1, 0, 0]
    assert goid_labels(rates, r_min=0.3, r_max=0.6).tolist() == [0, 0, 0, 1, 1, 0, 0, 0]


def test_round_stats_count_each_class() -> None:
    # 6 goals, 2 attempts each: rates 0, 0, 1/2, 1/2, 1, 1 -> 2 too hard, 2 GOID, 2 too easy
    stats = round_stats(np.array([0.0, 0.0, 0.5, 0.5, 1.0, 1.0]))
    assert stats == {"goal/goid_labels": 2.0, "goal/easy_labels": 2.0, "goal/hard_labels": 2.0,
                     "goal/goid_fraction": pytest.approx(1 / 3),
                     "goal/round_success": pytest.approx(0.5)}
    # the band's edges are GOID (0.1 and 0.9 inclusive); 0.95 is too easy, 0.05 too hard
    stats = round_stats(np.array([0.05, 0.1, 0.9, 0.95]))
    assert (stats["goal/hard_labels"], stats["goal/goid_labels"],
            stats["goal/easy_labels"]) == (1.0, 2.0, 1.0)
    assert stats["goal/round_success"] == pytest.approx(0.5)


def test_reached_any_step_or_last_step() -> None:
    passed_by = {"is_success": 0.0, "behaviour_goal_reached_at": 37}   # reached, then left
    stayed = {"is_success": 1.0, "behaviour_goal_reached_at": 12}
    never = {"is_success": 0.0, "behaviour_goal_reached_at": -1}
    assert [reached(i, "any") for i in (passed_by, stayed, never)] == [1.0, 1.0, 0.0]
    assert [reached(i, "last") for i in (passed_by, stayed, never)] == [0.0, 1.0, 0.0]
    assert reached({"is_success": 1.0}, "any") == 1.0   # no step recorded: the last step's
    assert reached({}, "any") == 0.0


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
        self.iters: list[tuple[int, int, int]] = []

    def train(self, goals: np.ndarray, labels: np.ndarray, outer_iters: int = 5,
              discriminator_iters: int = 200, generator_iters: int = 5) -> tuple[float, float]:
        self.calls.append((np.array(goals), np.array(labels)))
        self.iters.append((outer_iters, discriminator_iters, generator_iters))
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


def _obs() -> dict[str, np.ndarray]:
    return {"observation": np.zeros(2), "achieved_goal": np.zeros(2),
            "desired_goal": np.array([9.0, 9.0])}


def test_pretraining_waits_for_the_whole_warm_up() -> None:
    gan = _Gan()
    proposer = GoalGANProposer([0, 0], [10, 10], gan, new_goals=2, old_goals=1, attempts=2,
                               pretrain_after=5, pretrain_iters=(7, 3, 2), seed=0)
    stored = np.zeros((0, 2))
    proposer.set_state_source(lambda: (stored, stored))
    for n in range(5):   # fewer than 5 stored states: the env's own goal, no GAN training
        stored = np.full((n, 2), 1.0)
        assert proposer.propose(_obs()) == pytest.approx([9.0, 9.0])
        proposer.episode_end({"is_success": 0.0})
    assert gan.calls == [] and proposer.rounds == 0
    stored = np.array([[1.0, 1.0], [2.0, 2.0], [3.0, 3.0], [4.0, 4.0], [5.0, 5.0]])
    proposer.propose(_obs())
    assert len(gan.calls) == 1 and gan.iters[0] == (7, 3, 2)   # its own iterations
    # all five states, labelled good, in the GAN's [-1, 1]: 1 -> -0.8, ..., 5 -> 0
    assert set(np.round(gan.calls[0][0][:, 0], 6)) <= {-0.8, -0.6, -0.4, -0.2, 0.0}


def test_labels_are_success_rates_over_attempts_reached_at_any_step() -> None:
    gan = _Gan()
    proposer = GoalGANProposer([0, 0], [10, 10], gan, new_goals=3, old_goals=0, attempts=2,
                               goal_noise=0.0, seed=0)
    ags = np.array([[1.0, 1.0]])
    proposer.set_state_source(array_source(ags, ags))
    # goal 0: passed by in one attempt, missed in the other -> 1/2 (GOID); "last" would say 0
    # goal 1: reached in both -> 1 (too easy); goal 2: never -> 0 (too hard)
    infos = {(0, 0): {"is_success": 0.0, "behaviour_goal_reached_at": 50},
             (0, 1): {"is_success": 0.0, "behaviour_goal_reached_at": -1},
             (1, 0): {"is_success": 1.0, "behaviour_goal_reached_at": 3},
             (1, 1): {"is_success": 0.0, "behaviour_goal_reached_at": 9},
             (2, 0): {"is_success": 0.0, "behaviour_goal_reached_at": -1},
             (2, 1): {"is_success": 0.0, "behaviour_goal_reached_at": -1}}
    for e in range(6):   # round-robin: goals 0, 1, 2, 0, 1, 2
        proposer.propose(_obs())
        proposer.episode_end(infos[(e % 3, e // 3)])
    assert proposer.successes.tolist() == [[1.0, 0.0], [1.0, 1.0], [0.0, 0.0]]
    proposer.propose(_obs())   # the round ends
    assert gan.calls[-1][1].tolist() == [1, 0, 0]
    assert (proposer.stats["goal/goid_labels"], proposer.stats["goal/easy_labels"],
            proposer.stats["goal/hard_labels"], proposer.stats["goal/gan_goals"]) == (1, 1, 1, 3)
    assert proposer.stats["goal/round_success"] == pytest.approx(0.5)
    assert "goal/round_spread" in proposer.stats and proposer.stats["goal/rounds"] == 1


def test_label_reached_must_be_any_or_last() -> None:
    with pytest.raises(ValueError, match="label_reached='first'"):
        GoalGANProposer([0, 0], [1, 1], _Gan(), label_reached="first")


def _play(proposer: GoalGANProposer, episodes: int) -> list[np.ndarray]:
    goals = []
    for e in range(episodes):
        goals.append(proposer.propose(_obs()))
        proposer.episode_end({"is_success": float(e % 3 == 0),
                              "behaviour_goal_reached_at": 5 if e % 2 else -1})
    return goals


def test_checkpoint_mid_round_continues_like_the_uninterrupted_run() -> None:
    def make() -> GoalGANProposer:
        gan = LSGAN(2, noise_size=2, generator_layers=(8,), discriminator_layers=(8,),
                    batch_size=8, seed=3)
        p = GoalGANProposer([0, 0], [10, 10], gan, new_goals=2, old_goals=1, attempts=2,
                            gan_iters=(1, 2, 1), pretrain_after=2, seed=4)
        ags = np.array([[1.0, 1.0], [2.0, 3.0], [4.0, 1.0]])
        p.set_state_source(array_source(ags, ags))
        return p

    full = make()
    _play(full, 5)                       # pretrained at once, 5 episodes of the first round
    tree, arrays, tensors = state.capture(full)
    after = _play(full, 12)              # finishes the round, two more rounds
    resumed = make()
    state.restore(tree, arrays, tensors, into=resumed)
    assert resumed.pretrained and resumed.episode == 5   # 5 of the round's 3 x 2 episodes

    again = _play(resumed, 12)
    assert all(np.array_equal(a, b) for a, b in zip(after, again, strict=True))
    assert resumed.rounds == full.rounds and len(resumed.collection) == len(full.collection)


def test_input_noise_narrows_linearly_to_one() -> None:
    proposer = GoalGANProposer([0, 0], [1, 1], _Gan(), wide_noise=3.0, wide_rounds=4)
    scales = []
    for r in range(6):
        proposer.rounds = r
        scales.append(proposer.input_noise_scale())
    assert scales == pytest.approx([3.0, 2.5, 2.0, 1.5, 1.0, 1.0])
    assert GoalGANProposer([0, 0], [1, 1], _Gan()).input_noise_scale() == 1.0   # theirs


def test_wider_input_noise_spreads_the_generated_goals() -> None:
    gan = LSGAN(2, generator_layers=(16, 16), discriminator_layers=(16,), seed=0)
    narrow, wide = gan.sample(2000, 1.0), gan.sample(2000, 3.0)
    assert wide.std(axis=0).mean() > 1.5 * narrow.std(axis=0).mean()
    assert np.all(np.abs(wide) <= 1.0)   # still inside the generator's tanh range


def test_the_gan_trains_on_the_last_label_rounds_rounds() -> None:
    gan = _Gan()
    proposer = GoalGANProposer([0, 0], [10, 10], gan, new_goals=2, old_goals=0, attempts=1,
                               r_min=0.0, r_max=1.0, label_rounds=2, goal_noise=0.0, seed=0)
    ags = np.array([[1.0, 1.0]])
    proposer.set_state_source(array_source(ags, ags))
    rounds = []
    for _ in range(3):   # three rounds of 2 goals x 1 attempt; [0, 1] makes every goal GOID
        for _ in range(2):
            proposer.propose(_obs())
            proposer.episode_end({"is_success": 1.0})
        rounds.append(proposer.goals.copy())
    proposer.propose(_obs())   # ends round 3
    sizes = [len(goals) for goals, _labels in gan.calls[1:]]
    assert sizes == [2, 4, 4]   # round 1 alone, then rounds 1-2, then rounds 2-3
    assert np.allclose(proposer.from_unit(gan.calls[3][0]), np.concatenate(rounds[1:]))
    assert proposer.stats["goal/gan_goals"] == 4


def test_uniform_pretraining_needs_no_stored_states() -> None:
    gan = _Gan()
    proposer = GoalGANProposer([0, 0], [10, 10], gan, pretrain="uniform", pretrain_samples=300,
                               pretrain_iters=(2, 3, 4), seed=0)
    goal = proposer.propose(_obs())   # no state source at all
    assert proposer.pretrained and not np.allclose(goal, [9.0, 9.0])
    unit, labels = gan.calls[0]
    assert unit.shape == (300, 2) and labels.tolist() == [1.0] * 300 and gan.iters[0] == (2, 3, 4)
    assert np.all(np.abs(unit) <= 1.0) and unit.min() < -0.9 and unit.max() > 0.9
    with pytest.raises(ValueError, match="pretrain='random'"):
        GoalGANProposer([0, 0], [1, 1], _Gan(), pretrain="random")


def test_an_update_without_goid_goals_is_skipped_unless_asked_for() -> None:
    def run(train_without_goid: bool) -> tuple[_Gan, GoalGANProposer]:
        gan = _Gan()
        proposer = GoalGANProposer([0, 0], [10, 10], gan, new_goals=2, old_goals=0,
                                   attempts=2, label_rounds=1, seed=0,
                                   train_without_goid=train_without_goid)
        ags = np.array([[1.0, 1.0]])
        proposer.set_state_source(array_source(ags, ags))
        for _ in range(4):   # 2 goals x 2 attempts, every one reached: both too easy
            proposer.propose(_obs())
            proposer.episode_end({"is_success": 1.0})
        proposer.propose(_obs())
        return gan, proposer

    gan, proposer = run(train_without_goid=False)
    assert len(gan.calls) == 1   # the pretraining only
    assert proposer.stats["goal/gan_skipped"] == 1.0 and proposer.stats["goal/easy_labels"] == 2
    gan, proposer = run(train_without_goid=True)   # theirs: the GAN trains on 2 negatives
    assert len(gan.calls) == 2 and gan.calls[1][1].tolist() == [0, 0]
    assert proposer.stats["goal/gan_skipped"] == 0.0
