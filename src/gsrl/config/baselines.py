"""The baselines' config sections, each with its paper's or code's defaults: CHER, GoalGAN, MAP,
MEGA (``--set map.heat=0.5``)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from gsrl.config.schema import ConfigError, key


@dataclass
class CHERConfig:
    """CHER's curriculum over relabelled goals (Fang et al. 2019; their code's defaults)."""

    candidate_factor: float = key(2.0, ge=1.0, help=
        "relabelled candidates per minibatch element (CHER: 128 candidates for 64 picks)")
    subset_size: int = key(3, ge=0, help=
        "stochastic greedy: candidates scored per pick (CHER's code: 3); 0 = full greedy")
    lambda_start: float = key(1.0, ge=0.0, help=
        "weight of goal proximity at the first batch (CHER: 1)")
    lambda_growth: float = key(1e-4, ge=0.0, help=
        "lambda = lambda_start * (1 + lambda_growth)^t, t = sampled batches (CHER: 1e-4)")
    proximity: Literal["desired", "achieved"] = key("desired", help=
        "proximity reference: desired (the transition's desired goal, the paper) or achieved (its "
        "achieved goal at t, CHER's code)")


@dataclass
class GoalGANConfig:
    """GoalGAN's goal curriculum (Florensa et al. 2018; rllab-curriculum defaults)."""

    r_min: float = key(0.1, ge=0.0, le=1.0, help=
        "R_min: lower success bound of goals of intermediate difficulty (GOID)")
    r_max: float = key(0.9, ge=0.0, le=1.0, help=
        "R_max: upper success bound of GOID goals")
    new_goals: int = key(4, ge=1, help=
        "generated goals per round (theirs: 200 new : 100 old per TRPO iteration)")
    old_goals: int = key(2, ge=0, help=
        "goals replayed from past GOID goals per round")
    attempts: int = key(2, ge=1, help=
        "training episodes per goal per round: its success-rate estimate (2: GOID = 1 of 2)")
    goal_noise: float = key(2.0, ge=0.0, help=
        "std of Gaussian noise added to generated goals, goal units (theirs: 0.5 with a success "
        "radius of 0.3, i.e. ~1.7 radii; ours is 1.0)")
    collection_eps: float = key(0.3, ge=0.0, help=
        "a GOID goal is replayed only if no stored one is this close (theirs: coll_eps 0.3)")
    noise_size: int = key(4, ge=1, help=
        "generator input noise dimensions (theirs: 4)")
    generator_layers: tuple[int, ...] = key((256, 256), item_ge=1, nonempty=True, help=
        "generator hidden layers, ReLU (theirs: 256, 256)")
    discriminator_layers: tuple[int, ...] = key((128, 128), item_ge=1, nonempty=True, help=
        "discriminator hidden layers, ReLU (theirs: 128, 128)")
    lr: float = key(1e-3, gt=0.0, help=
        "Adam learning rate of generator and discriminator (theirs: 1e-3)")
    batch_size: int = key(128, ge=1, help=
        "GAN minibatch (theirs: 128)")
    outer_iters: int = key(5, ge=1, help=
        "GAN outer iterations per round (theirs: 5)")
    discriminator_iters: int = key(200, ge=0, help=
        "discriminator steps per outer iteration (theirs: 200)")
    generator_iters: int = key(5, ge=0, help=
        "generator steps per outer iteration (theirs: 5)")
    pretrain_samples: int = key(1000, ge=1, help=
        "warm-up achieved goals the GAN is first trained on, all labelled good (smart_init)")
    pretrain: Literal["uniform", "warmup"] = key("uniform", help=
        "what the GAN is first trained on: uniform (goals uniform over the goal bounds: their "
        "pretrain_uniform) or warmup (achieved goals of the warm-up: their smart_init)")
    pretrain_outer_iters: int = key(20, ge=1, help=
        "GAN outer iterations of that pretraining (theirs: as many as a round's)")
    label_reached: Literal["any", "last"] = key("any", help=
        "which episodes reached a goal for its label: any (at some step: their goal_reached, "
        "episodes ending on the goal) or last (at the last step, gsrl's success elsewhere)")
    label_rounds: int = key(3, ge=1, help=
        "the GAN trains on the labelled goals of this many most recent rounds (theirs: 1)")
    wide_noise: float = key(1.0, ge=0.0, help=
        "std of the generator's input noise in the first round; falls linearly to 1 (theirs) over "
        "wide_rounds rounds")
    wide_rounds: int = key(4, ge=1, help=
        "rounds over which the generator's input noise falls to 1")
    train_without_goid: bool = key(False, help=
        "train the GAN on labels without a single GOID goal (theirs: true); false skips the "
        "update, keeping the generator as it was")

    def check(self) -> None:
        """GOID's bounds are ordered."""
        if self.r_min > self.r_max:
            raise ConfigError(f"goalgan.r_min={self.r_min} must be <= goalgan.r_max={self.r_max}")


@dataclass
class MAPConfig:
    """MAP's landmark planner (Huang et al. 2019; their 2D-maze script's settings)."""

    n_landmarks: int = key(100, ge=1, help=
        "landmarks chosen by farthest point sampling (their 2D maze: 100)")
    initial_samples: int = key(500, ge=1, help=
        "stored achieved goals FPS chooses landmarks from (their 2D maze: 500)")
    edge_cutoff: float = key(4.0, gt=0.0, help=
        "edges longer than this many steps are removed, except each node's nearest neighbour "
        "(theirs: clip_v = -4)")
    far_threshold: float = key(10.0, ge=0.0, help=
        "plan via landmarks only when the target is estimated farther, in steps (theirs: -10)")
    heat: float = key(0.9, ge=0.0, help=
        "subgoal sampled from softmax(-heat * path length) (theirs: 0.9); 0 = shortest path")
    replan_every: int = key(1, ge=1, help=
        "env steps between subgoal choices (theirs: every step)")
    distance_floor: bool = key(True, help=
        "no critic distance shorter than the goal-space gap / the env's max step per axis (a "
        "guard against SB3's unclipped critic over-estimating; theirs: none)")
    eval_planner: bool = key(True, help=
        "evaluate with the planner (their test-time setting); false = plain policy")
    train_planner: bool = key(False, help=
        "also plan during training (theirs: no, training is plain HER)")
    saved_pool: int = key(10_000, ge=1, help=
        "stored states saved with the model for planning at `gsrl eval`")

    def check(self) -> None:
        """Landmarks are chosen from the sampled states."""
        if self.n_landmarks > self.initial_samples:
            raise ConfigError(f"map.n_landmarks={self.n_landmarks} must be <= "
                              f"map.initial_samples={self.initial_samples}")


@dataclass
class MEGAConfig:
    """MEGA's minimum-density goal choice (Pitis et al. 2020; mrl's defaults)."""

    candidates: int = key(100, ge=1, help=
        "achieved goals sampled from the buffer per choice (MEGA: 100)")
    kde_samples: int = key(10_000, ge=1, help=
        "achieved goals the KDE is refitted on before each choice (MEGA: 10000)")
    bandwidth: float = key(0.1, gt=0.0, help=
        "Gaussian KDE bandwidth on normalised goals (MEGA: 0.1)")
    initial_cutoff: float = key(-3.0, le=0.0, help=
        "starting (and largest) value cutoff for reachable goals (mrl: -3)")
    cutoff_low: float = key(0.3, ge=0.0, le=1.0, help=
        "behaviour-goal success rate at or below which the cutoff rises by 1 (mrl: 0.3)")
    cutoff_high: float = key(0.7, ge=0.0, le=1.0, help=
        "success rate at or above which the cutoff falls by 1 (mrl: 0.7)")
    cutoff_window: int = key(10, ge=1, help=
        "behaviour-goal outcomes per cutoff adjustment (mrl: 10)")
    go_explore: float = key(0.1, ge=0.0, le=1.0, help=
        "go-explore: extra random-action probability per step at which the behaviour goal was "
        "already reached this episode (mrl: go_eexplore 0.1); 0 = off")

    def check(self) -> None:
        """The cutoff's success band is ordered."""
        if self.cutoff_low >= self.cutoff_high:
            raise ConfigError(f"mega.cutoff_low={self.cutoff_low} must be < "
                              f"mega.cutoff_high={self.cutoff_high}")
