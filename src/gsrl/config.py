"""Run configuration: one dataclass of hyper-parameters, one line of help per field.

The defaults are the paper's DDPG + HER settings (App. F.3) where the paper gives them.
A configuration is built from defaults, then an optional YAML file, then ``--set key=value``
overrides; every step is validated, and a bad key or value raises :class:`ConfigError` with a
one-line message naming the key, the value and what is allowed.

Nested sections use dotted keys: ``--set dqn.exploration_fraction=0.3``.
"""

from __future__ import annotations

import dataclasses
import itertools
import math
import numbers
import types
import typing
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

import yaml


class ConfigError(ValueError):
    """A configuration key or value is not allowed (the message is one line)."""


UNSET: Any = None
"""The default of a key that :func:`gsrl.resolve.resolve_config` fills in (the env's recipe,
the GSRL variant): ``None`` until resolved, as OmegaConf's ``MISSING``. Typed as the key's
type, since every consumer of a configuration gets it resolved."""


ALGOS = ("her", "gsrl", "cher", "goalgan", "map", "mega")
BACKBONES = ("auto", "ddpg", "td3", "sac", "dqn")

# Sec. 4 / Fig. 6 g-h / Table 1: every ablation is a preset of the same code, not a fork.
VARIANTS: dict[str, dict[str, Any]] = {
    "NOGroup": {"n_groups": 1},
    "UNCERT2": {"group_mode": "uncertain", "n_groups": 2},
    "UNCERT3": {"group_mode": "uncertain", "n_groups": 3},
    "UNCERT4": {"group_mode": "uncertain", "n_groups": 4},
    "NEIGH3": {"group_mode": "neighbour", "n_groups": 3},
    "DISCRETE10": {"bins": 10},
    "DISCRETE20": {"bins": 20},
    "DISCRETE30": {"bins": 30},
    "ALL": {"related_fraction": 0.0},
    "RELATED": {"related_fraction": 1.0},
    # beyond the paper (issue 11). The default is the deep route: the route along the graph
    # (below) with goals scored by their depth on the graph (+1 per hop from the start) and no
    # hop curriculum. "deep" names it.
    "deep": {"target_share": 0.5, "give_up": 3, "waypoint_hops": 8,
             "waypoints_to_target": False, "eval_waypoints": True,
             "eval_waypoint_patience": 25, "reach": "none", "depth": 1.0},
    # the default before the deep route: the route along the graph (waypoints on exploration
    # episodes, the real target on half the episodes once reached, test-time planning on the
    # graph that drops a waypoint not reached in 25 steps) with the hop curriculum
    "route": {"target_share": 0.5, "give_up": 3, "waypoint_hops": 8,
              "waypoints_to_target": False, "eval_waypoints": True,
              "eval_waypoint_patience": 25, "reach": "hops", "depth": 0.0},
    # the route's first form: waypoints on every episode, no test-time planning
    "waypoints": {"target_share": 0.5, "give_up": 3, "waypoint_hops": 8,
                  "waypoints_to_target": True, "eval_waypoints": False,
                  "eval_waypoint_patience": 0, "reach": "hops", "depth": 0.0},
    # the default before the route (issue 11's frontier fixes only: certainty, s_last, go-explore,
    # the hop cutoff, uniform replay), as measured in
    # docs/results/hard_mazes_frontier_vs_her_5seeds and u_mazes_frontier_vs_her
    "frontier": {"target_share": 0.0, "give_up": 0, "waypoint_hops": 0,
                 "waypoints_to_target": True, "eval_waypoints": False,
                 "eval_waypoint_patience": 0, "reach": "hops", "depth": 0.0},
    # the paper's algorithm (Sec. 3 as DESIGN.md reads it): every beyond-the-paper key off
    "paper": {"group_mode": "uncertain", "n_groups": 3, "related_fraction": 1.0,
              "certainty": "degree",
              "last_candidate": "always", "go_explore": 0.0,
              "reach": "none", "target_share": 0.0, "give_up": 0,
              "depth": 0.0,
              "waypoint_hops": 0, "waypoints_to_target": True, "eval_waypoints": False,
              "eval_waypoint_patience": 0},
}


GSRL_DEFAULTS: dict[str, Any] = {
    "bins": 20, "group_mode": "uncertain", "n_groups": 3, "related_fraction": 0.0,
    "certainty": "good_turing", "last_candidate": "boundary", "go_explore": 0.1,
    "reach": "none", "target_share": 0.5, "give_up": 3, "depth": 1.0,
    "waypoint_hops": 8, "waypoints_to_target": False, "eval_waypoint_patience": 25,
    "eval_waypoints": True,
}
"""The value of every GSRL key a variant may set, where neither the user nor the run's
``gsrl.variant`` sets it (these are the default method's: the ``deep`` keys on ``UNCERT3``)."""

@dataclass
class DQNConfig:
    """Settings used only by the DQN backbone (discrete actions)."""

    exploration_fraction: float = 0.3
    """fraction of training over which epsilon decays linearly"""
    exploration_initial_eps: float = 1.0
    """initial epsilon of the epsilon-greedy behaviour policy"""
    exploration_final_eps: float = 0.05
    """final epsilon of the epsilon-greedy behaviour policy"""
    target_update_interval: int = 500
    """env steps between hard target-network updates"""


@dataclass
class GSRLConfig:
    """Settings of GSRL's graph, groups, selector and related sampling (paper Sec. 3, F.3).

    Keys left empty (``None``) take the value of ``variant``'s preset (:data:`VARIANTS`), else
    :data:`GSRL_DEFAULTS`; :func:`gsrl.resolve.resolve_config` fills them in.
    """

    variant: str = "UNCERT3"
    """ablation preset (sets the keys below unless given explicitly): NOGroup, UNCERT2,
    UNCERT3, UNCERT4, NEIGH3, DISCRETE10, DISCRETE20, DISCRETE30, ALL, RELATED; paper = the
    paper's algorithm, every beyond-the-paper key below at its paper value; deep = the
    default; route = the default before it (the hop curriculum, no depth score); waypoints =
    the route without test-time planning; frontier = the default before the route (no
    waypoints, no target episodes)"""
    bins: int = UNSET
    """K: uniform bins per goal dimension of the discretiser (F.3: 20)"""
    group_mode: str = UNSET
    """boundary division: uncertain (UNCERT-N) or neighbour (NEIGH-N) (Sec. 3.1, Fig. 3)"""
    n_groups: int = UNSET
    """N: number of groups (F.3: 3); 1 = NOGroup (the whole boundary)"""
    max_degree: int = 0
    """|A| for continuous actions (Def. 1): 0 = the env preset's (3^d if it sets none: a cell
    and its 8 neighbours in 2-D); -1 = every cell one step can reach,
    (2*ceil(max_step/bin_width)+1)^d"""
    related_fraction: float = UNSET
    """share of each batch drawn from related episodes (Eq. 7): 1 = the paper (RELATED),
    0 = uniform replay (ALL; the default, measured better on the far-goal mazes)"""
    related_anchor: str = "last"
    """anchor of related sampling after an episode: last (its final cell, the current state
    s of Eq. 7) or episode (every cell it visited)"""
    selector_lr: float = 1e-3
    """Adam learning rate of the group selector (F.3: 1e-3)"""
    selector_l2: float = 1e-4
    """alpha: L2 weight of the selector loss (Eq. 5)"""
    selector_embed_dim: int = 32
    """d: width of the learned group embedding F (Eq. 2)"""
    selector_hidden: int = 64
    """hidden units of the selector's ReLU MLP (Eq. 3)"""
    selector_buffer: int = 256
    """hindsight labels kept for selector training (FIFO)"""
    selector_batch: int = 32
    """labels per selector gradient step"""
    selector_steps: int = 4
    """selector gradient steps after each new label (Alg. 1 line 18)"""
    epsilon_labels: int = 50
    """labels over which the selector's epsilon-greedy decays from 1 to 0.05"""
    certainty: str = UNSET
    """beyond the paper: degree (Def. 1: out-degree / distinct actions, the paper) or
    good_turing (uncertainty = round(|A| * share of successors seen once))"""
    last_candidate: str = UNSET
    """beyond the paper: s_last is a goal candidate always (the paper) or only while on the
    boundary (boundary)"""
    go_explore: float = UNSET
    """beyond the paper: extra random-action probability per step at the reached behaviour
    goal (MEGA's go-explore: 0.1); 0 = the paper"""
    reach: str = UNSET
    """beyond the paper: goal candidates only where reachable from the start, the cutoff
    following success on behaviour goals: none (the paper); hops (graph hops from the start
    <= H, H x1.5 or /1.5 per 10 outcomes, from reach_hops)"""
    reach_hops: int = 10
    """starting hop radius H of reach=hops"""
    target_share: float = UNSET
    """beyond the paper: probability that an episode's behaviour goal is the real target g*
    itself, once g*'s cell is a graph node (it has been reached); 0 = always Eq. (4)"""
    give_up: int = UNSET
    """beyond the paper: a goal cell missed this many episodes in a row ranks below every
    other candidate until it is reached again; 0 = never (the paper)"""
    depth: float = UNSET
    """beyond the paper: goal score + depth * hops(s_0 -> g), the graph's hop count from the
    episode's start (deeper along recorded transitions beats straight-line value); 0 = Eq. (4)"""
    waypoint_hops: int = UNSET
    """beyond the paper: while the behaviour goal is more than this many graph hops ahead, the
    policy is given the cell this many hops ahead on the graph's shortest path to it; 0 = the
    behaviour goal itself (the paper)"""
    waypoints_to_target: bool = UNSET
    """beyond the paper, with waypoint_hops > 0: also give waypoints on episodes whose behaviour
    goal is the real target (target_share); false = those episodes act for the target itself"""
    eval_waypoint_patience: int = UNSET
    """with eval_waypoints: a waypoint not reached in this many steps ends test-time planning
    for the episode (the policy then acts for the target itself); 0 = no limit"""
    eval_waypoints: bool = UNSET
    """beyond the paper: evaluation plans on the graph too (test-time waypoints towards the
    real target, as MAP plans at test time; needs waypoint_hops > 0); false = the policy alone"""


@dataclass
class CHERConfig:
    """CHER's curriculum over relabelled goals (Fang et al. 2019; their code's defaults)."""

    candidate_factor: float = 2.0
    """relabelled candidates per minibatch element (CHER: 128 candidates for 64 picks)"""
    subset_size: int = 3
    """stochastic greedy: candidates scored per pick (CHER's code: 3); 0 = full greedy"""
    lambda_start: float = 1.0
    """weight of goal proximity at the first batch (CHER: 1)"""
    lambda_growth: float = 1e-4
    """lambda = lambda_start * (1 + lambda_growth)^t, t = sampled batches (CHER: 1e-4)"""
    proximity: str = "desired"
    """proximity reference: desired (the transition's desired goal, the paper) or achieved
    (its achieved goal at t, CHER's code)"""


@dataclass
class GoalGANConfig:
    """GoalGAN's goal curriculum (Florensa et al. 2018; rllab-curriculum defaults)."""

    r_min: float = 0.1
    """R_min: lower success bound of goals of intermediate difficulty (GOID)"""
    r_max: float = 0.9
    """R_max: upper success bound of GOID goals"""
    new_goals: int = 4
    """generated goals per round (theirs: 200 new : 100 old per TRPO iteration)"""
    old_goals: int = 2
    """goals replayed from past GOID goals per round"""
    attempts: int = 2
    """training episodes per goal per round: its success-rate estimate (2: GOID = 1 of 2)"""
    goal_noise: float = 2.0
    """std of Gaussian noise added to generated goals, goal units (theirs: 0.5 with a success
    radius of 0.3, i.e. ~1.7 radii; ours is 1.0)"""
    collection_eps: float = 0.3
    """a GOID goal is replayed only if no stored one is this close (theirs: coll_eps 0.3)"""
    noise_size: int = 4
    """generator input noise dimensions (theirs: 4)"""
    generator_layers: tuple[int, ...] = (256, 256)
    """generator hidden layers, ReLU (theirs: 256, 256)"""
    discriminator_layers: tuple[int, ...] = (128, 128)
    """discriminator hidden layers, ReLU (theirs: 128, 128)"""
    lr: float = 1e-3
    """Adam learning rate of generator and discriminator (theirs: 1e-3)"""
    batch_size: int = 128
    """GAN minibatch (theirs: 128)"""
    outer_iters: int = 5
    """GAN outer iterations per round (theirs: 5)"""
    discriminator_iters: int = 200
    """discriminator steps per outer iteration (theirs: 200)"""
    generator_iters: int = 5
    """generator steps per outer iteration (theirs: 5)"""
    pretrain_samples: int = 1000
    """warm-up achieved goals the GAN is first trained on, all labelled good (smart_init)"""
    pretrain: str = "uniform"
    """what the GAN is first trained on: uniform (goals uniform over the goal bounds: their
    pretrain_uniform) or warmup (achieved goals of the warm-up: their smart_init)"""
    pretrain_outer_iters: int = 20
    """GAN outer iterations of that pretraining (theirs: as many as a round's)"""
    label_reached: str = "any"
    """which episodes reached a goal for its label: any (at some step: their goal_reached,
    episodes ending on the goal) or last (at the last step, gsrl's success elsewhere)"""
    label_rounds: int = 3
    """the GAN trains on the labelled goals of this many most recent rounds (theirs: 1)"""
    wide_noise: float = 1.0
    """std of the generator's input noise in the first round; falls linearly to 1 (theirs)
    over wide_rounds rounds"""
    wide_rounds: int = 4
    """rounds over which the generator's input noise falls to 1"""
    train_without_goid: bool = False
    """train the GAN on labels without a single GOID goal (theirs: true); false skips the
    update, keeping the generator as it was"""


@dataclass
class MAPConfig:
    """MAP's landmark planner (Huang et al. 2019; their 2D-maze script's settings)."""

    n_landmarks: int = 100
    """landmarks chosen by farthest point sampling (their 2D maze: 100)"""
    initial_samples: int = 500
    """stored achieved goals FPS chooses landmarks from (their 2D maze: 500)"""
    edge_cutoff: float = 4.0
    """edges longer than this many steps are removed, except each node's nearest neighbour
    (theirs: clip_v = -4)"""
    far_threshold: float = 10.0
    """plan via landmarks only when the target is estimated farther, in steps (theirs: -10)"""
    heat: float = 0.9
    """subgoal sampled from softmax(-heat * path length) (theirs: 0.9); 0 = shortest path"""
    replan_every: int = 1
    """env steps between subgoal choices (theirs: every step)"""
    distance_floor: bool = True
    """no critic distance shorter than the goal-space gap / the env's max step per axis (a
    guard against SB3's unclipped critic over-estimating; theirs: none)"""
    eval_planner: bool = True
    """evaluate with the planner (their test-time setting); false = plain policy"""
    train_planner: bool = False
    """also plan during training (theirs: no, training is plain HER)"""
    saved_pool: int = 10_000
    """stored states saved with the model for planning at `gsrl eval`"""


@dataclass
class MEGAConfig:
    """MEGA's minimum-density goal choice (Pitis et al. 2020; mrl's defaults)."""

    candidates: int = 100
    """achieved goals sampled from the buffer per choice (MEGA: 100)"""
    kde_samples: int = 10_000
    """achieved goals the KDE is refitted on before each choice (MEGA: 10000)"""
    bandwidth: float = 0.1
    """Gaussian KDE bandwidth on normalised goals (MEGA: 0.1)"""
    initial_cutoff: float = -3.0
    """starting (and largest) value cutoff for reachable goals (mrl: -3)"""
    cutoff_low: float = 0.3
    """behaviour-goal success rate at or below which the cutoff rises by 1 (mrl: 0.3)"""
    cutoff_high: float = 0.7
    """success rate at or above which the cutoff falls by 1 (mrl: 0.7)"""
    cutoff_window: int = 10
    """behaviour-goal outcomes per cutoff adjustment (mrl: 10)"""
    go_explore: float = 0.1
    """go-explore: extra random-action probability per step at which the behaviour goal was
    already reached this episode (mrl: go_eexplore 0.1); 0 = off"""


@dataclass
class TrainConfig:
    """Everything one training run needs (CleanRL style: one field, one line of help)."""

    env: str = "PointMaze-U"
    """environment id (see `gsrl envs`)"""
    maze: str = ""
    """a custom maze for env PointMaze, PointMaze-Far, GridMaze or GridMaze-Far: a file path
    or the maze text (# wall, . free, S start, G goal; README "Your own maze"); the run
    records the text and trains on env {family}-{maze name}(-Far)"""
    train_episode_steps: int = UNSET
    """steps per training episode; empty = the env's recipe (F.2: 200; FetchPush: 50)"""
    eval_episode_steps: int = UNSET
    """steps per evaluation episode (success at the last); empty = the env's recipe (F.2: 500)"""
    algo: str = "gsrl"
    """method: gsrl (the paper), her (DDPG/DQN + HER alone), or a baseline: cher, goalgan,
    map, mega"""
    backbone: str = "auto"
    """off-policy learner: auto (ddpg: continuous, dqn: discrete actions), ddpg, td3, sac, dqn"""
    steps: int = UNSET
    """total environment steps; empty = the env's recipe (mazes: 100k; FetchPush: 500k)"""
    seed: int = 0
    """random seed (numpy, torch, envs)"""
    recipe: str = "default"
    """the env's training recipe the keys left empty come from (`gsrl envs` lists them):
    default (the settings measured to learn on that env here) or paper (App. F.2/F.3)"""

    # --- backbone, paper App. F.3 ---
    learning_rate: float = UNSET
    """Adam learning rate of actor and critic (F.3: 5e-4; FetchPush: 1e-3)"""
    net_arch: tuple[int, ...] = (256, 256, 256)
    """hidden layers of actor and critic, ReLU (F.3: 3 x 256)"""
    batch_size: int = UNSET
    """minibatch size (F.3: 256; FetchPush: 512)"""
    gamma: float = UNSET
    """discount factor (the HER benchmark's 0.98)"""
    tau: float = UNSET
    """soft target update rate, 1 - polyak (F.3: polyak 0.98; FetchPush: 0.0125)"""
    target_update: str = UNSET
    """when DDPG/TD3's target networks move by tau: step (after every gradient step, SB3) or
    phase (once after each episode's gradient steps, the HER code's update_target_net)"""
    buffer_size: int = 1_000_000
    """replay buffer capacity in transitions (HER benchmark: 1e6)"""
    learning_starts: int = 1000
    """env steps of uniformly random actions before learning starts (>= one episode)"""
    gradient_steps: int = UNSET
    """gradient steps after each collected episode (F.3: 50 batches per trajectory;
    FetchPush: 10 per 50-step episode)"""
    action_noise: float = UNSET
    """std of additive Gaussian action noise, in units of the action range (F.3: 0.2)"""
    random_action_prob: float = UNSET
    """probability of a uniformly random action (F.3: 0.2; FetchPush: 0.3)"""
    normalize: bool | None = None
    """running mean/std normalisation of observations and goals before the networks (HER
    benchmark; achieved and desired goals share one statistic); empty = the env's recipe: on
    for the MuJoCo tasks and other envs, off for the built-in point and grid mazes, where it
    measured slower (docs/results/backbone_ufar)"""
    normalize_clip: float = 5.0
    """normalised inputs are clipped to +- this (HER benchmark: 5)"""
    target_clip: bool | None = None
    """clip DDPG/TD3's TD target to the return range the rewards allow, [-1/(1-gamma), 0] for
    -1/0 rewards (HER benchmark's clip_return); empty = the env's recipe, as for normalize"""
    action_l2: float | None = None
    """weight of the L2 penalty on the actor's (scaled) actions in DDPG/TD3's actor loss (HER
    benchmark: 1.0; 0 = off); empty = the env's recipe, as for normalize"""

    # --- HER ---
    n_sampled_goal: int = 4
    """HER virtual goals per real transition (4 -> relabel probability 0.8, F.3)"""
    goal_selection_strategy: str = "future"
    """HER relabelling strategy: future, final, episode"""

    dqn: DQNConfig = field(default_factory=DQNConfig)
    """DQN-only settings"""
    gsrl: GSRLConfig = field(default_factory=GSRLConfig)
    """GSRL-only settings"""
    cher: CHERConfig = field(default_factory=CHERConfig)
    """CHER-only settings"""
    goalgan: GoalGANConfig = field(default_factory=GoalGANConfig)
    """GoalGAN-only settings"""
    map: MAPConfig = field(default_factory=MAPConfig)
    """MAP-only settings"""
    mega: MEGAConfig = field(default_factory=MEGAConfig)
    """MEGA-only settings"""
    graph_stats: bool = True
    """log graph/nodes, graph/edges, graph/boundary for every algo (HER: a passive graph)"""
    goal_low: tuple[float, ...] = ()
    """lower goal-space bounds of the discretiser (and GoalGAN), one per goal dimension;
    empty = the env preset's (needed for envs whose bounds gsrl cannot infer)"""
    goal_high: tuple[float, ...] = ()
    """upper goal-space bounds, with goal_low"""

    # --- evaluation and bookkeeping ---
    eval_freq: int = UNSET
    """env steps between evaluations on the evaluation goal; empty = the env's recipe"""
    eval_episodes: int = 10
    """episodes per evaluation (deterministic actions, success at the last step)"""
    eval_envs: int = 10
    """an evaluation plays its episodes side by side in min(eval_envs, eval_episodes) envs, one
    batched forward pass per step; 1 = one after another (as before 2026-12-17)"""
    eval_policy_alone: bool = True
    """a run that plans at test time (map.eval_planner, gsrl.eval_waypoints) also evaluates
    the policy alone at each evaluation (eval_policy/success_rate); false skips it (one
    evaluation per eval_freq instead of two)"""
    threads: int = 2
    """torch CPU threads for this run (2 measured 1.56x faster than 1 for one DDPG run on 2
    cores; use 1 per run when several runs share the machine)"""
    map_episodes: tuple[int, ...] = (10, 50, 100)
    """GSRL: training episodes at which to save the map (graph, boundary, groups, goal)"""
    progress_bar: bool = True
    """show a progress bar while training"""
    checkpoint_every: int = UNSET
    """env steps between checkpoints for --resume (taken at the next episode end; 0: only on
    SIGINT/SIGTERM); empty = the env's recipe"""
    checkpoint_keep: int = 2
    """checkpoints kept in RUN_DIR/checkpoints (older ones are deleted)"""
    device: str = "cpu"
    """torch device"""

    def validate(self) -> TrainConfig:
        """Check types and value ranges; raise :class:`ConfigError` naming the first bad value.

        Types are checked too (floats finite, integers within int64), so a configuration built
        in Python (``TrainConfig(steps="10")``) fails here, not deep inside training.

        With a ``maze``, its env id (``env``) is registered in this process
        (:func:`register_maze`), so every process that validates the config knows the env.
        """
        _check_types(self)
        if self.maze:
            register_maze(self)
        from gsrl.envs.recipes import RECIPE_NAMES

        _check_choice("algo", self.algo, ALGOS)
        _check_choice("backbone", self.backbone, BACKBONES)
        _check_choice("recipe", self.recipe, RECIPE_NAMES)
        _check_choice("goal_selection_strategy", self.goal_selection_strategy,
                      ("future", "final", "episode"))
        for name in ("steps", "batch_size", "buffer_size", "eval_freq", "eval_episodes", "threads",
                     "n_sampled_goal", "eval_envs"):
            _check_range(name, getattr(self, name), low=1)
        for name in ("learning_starts", "gradient_steps", "seed", "checkpoint_every",
                     "train_episode_steps", "eval_episode_steps"):
            _check_range(name, getattr(self, name), low=0)
        _check_range("checkpoint_keep", self.checkpoint_keep, low=1)
        _check_range("learning_rate", self.learning_rate, low=0.0, low_open=True)
        _check_range("gamma", self.gamma, low=0.0, high=1.0, low_open=True)
        # numpy's global seeding (SB3's set_random_seed) takes 0 .. 2**32 - 1 only
        _check_range("seed", self.seed, low=0, high=MAX_SEED)
        _check_range("threads", self.threads, low=1, high=MAX_THREADS)
        _check_device(self.device)
        _check_range("tau", self.tau, low=0.0, high=1.0, low_open=True)
        _check_choice("target_update", self.target_update, ("step", "phase"))
        if self.target_update == "phase" and self.backbone in ("sac", "dqn"):
            raise ConfigError(f"target_update=phase needs backbone ddpg or td3 (got "
                              f"{self.backbone}: SB3's own update)")
        _check_range("action_noise", self.action_noise, low=0.0)
        _check_range("random_action_prob", self.random_action_prob, low=0.0, high=1.0)
        _check_range("normalize_clip", self.normalize_clip, low=0.0, low_open=True)
        _check_range("action_l2", self.action_l2, low=0.0)
        if any(e < 1 for e in self.map_episodes):
            raise ConfigError(f"map_episodes={list(self.map_episodes)}: episodes are >= 1")
        if len(self.goal_low) != len(self.goal_high):
            raise ConfigError(f"goal_low={list(self.goal_low)} and goal_high="
                              f"{list(self.goal_high)} need the same number of values")
        if any(not (math.isfinite(lo) and math.isfinite(hi) and lo < hi)
               for lo, hi in zip(self.goal_low, self.goal_high, strict=True)):
            raise ConfigError(f"goal_low={list(self.goal_low)} must be < goal_high="
                              f"{list(self.goal_high)} (finite) in every dimension")
        if not self.net_arch or any(n < 1 for n in self.net_arch):
            raise ConfigError(f"net_arch={list(self.net_arch)}: need one or more layer sizes >= 1")
        d = self.dqn
        _check_range("dqn.exploration_fraction", d.exploration_fraction, low=0.0, high=1.0)
        _check_range("dqn.exploration_initial_eps", d.exploration_initial_eps, low=0.0, high=1.0)
        _check_range("dqn.exploration_final_eps", d.exploration_final_eps, low=0.0, high=1.0)
        _check_range("dqn.target_update_interval", d.target_update_interval, low=1)
        g = self.gsrl
        _check_choice("gsrl.variant", g.variant, tuple(VARIANTS))
        _check_choice("gsrl.group_mode", g.group_mode, ("uncertain", "neighbour"))
        _check_choice("gsrl.related_anchor", g.related_anchor, ("last", "episode"))
        _check_choice("gsrl.certainty", g.certainty, ("degree", "good_turing"))
        _check_choice("gsrl.reach", g.reach, ("none", "hops"))
        _check_range("gsrl.reach_hops", g.reach_hops, low=1)
        _check_choice("gsrl.last_candidate", g.last_candidate, ("always", "boundary"))
        _check_range("gsrl.go_explore", g.go_explore, low=0.0, high=1.0)
        _check_range("gsrl.target_share", g.target_share, low=0.0, high=1.0)
        _check_range("gsrl.give_up", g.give_up, low=0)
        _check_range("gsrl.depth", g.depth, low=0.0)
        _check_range("gsrl.waypoint_hops", g.waypoint_hops, low=0)
        _check_range("gsrl.eval_waypoint_patience", g.eval_waypoint_patience, low=0)
        if g.eval_waypoints and g.waypoint_hops is not None and g.waypoint_hops < 1:
            raise ConfigError("gsrl.eval_waypoints=true needs gsrl.waypoint_hops >= 1 (the "
                              "waypoints' spacing), got 0")
        _check_range("gsrl.bins", g.bins, low=2)
        _check_range("gsrl.n_groups", g.n_groups, low=1)
        _check_range("gsrl.max_degree", g.max_degree, low=-1)
        _check_range("gsrl.related_fraction", g.related_fraction, low=0.0, high=1.0)
        _check_range("gsrl.selector_lr", g.selector_lr, low=0.0, low_open=True)
        _check_range("gsrl.selector_l2", g.selector_l2, low=0.0)
        for name in ("selector_embed_dim", "selector_hidden", "selector_buffer",
                     "selector_batch", "epsilon_labels"):
            _check_range(f"gsrl.{name}", getattr(g, name), low=1)
        _check_range("gsrl.selector_steps", g.selector_steps, low=0)
        self._validate_baselines()
        return self

    def _validate_baselines(self) -> None:
        c = self.cher
        _check_range("cher.candidate_factor", c.candidate_factor, low=1.0)
        _check_range("cher.subset_size", c.subset_size, low=0)
        _check_range("cher.lambda_start", c.lambda_start, low=0.0)
        _check_range("cher.lambda_growth", c.lambda_growth, low=0.0)
        _check_choice("cher.proximity", c.proximity, ("desired", "achieved"))
        gg = self.goalgan
        _check_range("goalgan.r_min", gg.r_min, low=0.0, high=1.0)
        _check_range("goalgan.r_max", gg.r_max, low=0.0, high=1.0)
        if gg.r_min > gg.r_max:
            raise ConfigError(f"goalgan.r_min={gg.r_min} must be <= goalgan.r_max={gg.r_max}")
        for name in ("new_goals", "attempts", "noise_size", "batch_size", "outer_iters",
                     "pretrain_samples", "pretrain_outer_iters", "label_rounds",
                     "wide_rounds"):
            _check_range(f"goalgan.{name}", getattr(gg, name), low=1)
        for name in ("old_goals", "discriminator_iters", "generator_iters"):
            _check_range(f"goalgan.{name}", getattr(gg, name), low=0)
        _check_choice("goalgan.label_reached", gg.label_reached, ("any", "last"))
        _check_choice("goalgan.pretrain", gg.pretrain, ("uniform", "warmup"))
        _check_range("goalgan.goal_noise", gg.goal_noise, low=0.0)
        _check_range("goalgan.wide_noise", gg.wide_noise, low=0.0)
        _check_range("goalgan.collection_eps", gg.collection_eps, low=0.0)
        _check_range("goalgan.lr", gg.lr, low=0.0, low_open=True)
        for name in ("generator_layers", "discriminator_layers"):
            layers = getattr(gg, name)
            if not layers or any(n < 1 for n in layers):
                raise ConfigError(f"goalgan.{name}={list(layers)}: need one or more layer "
                                  "sizes >= 1")
        m = self.map
        for name in ("n_landmarks", "initial_samples", "replan_every", "saved_pool"):
            _check_range(f"map.{name}", getattr(m, name), low=1)
        if m.n_landmarks > m.initial_samples:
            raise ConfigError(f"map.n_landmarks={m.n_landmarks} must be <= "
                              f"map.initial_samples={m.initial_samples}")
        _check_range("map.edge_cutoff", m.edge_cutoff, low=0.0, low_open=True)
        _check_range("map.far_threshold", m.far_threshold, low=0.0)
        _check_range("map.heat", m.heat, low=0.0)
        e = self.mega
        for name in ("candidates", "kde_samples", "cutoff_window"):
            _check_range(f"mega.{name}", getattr(e, name), low=1)
        _check_range("mega.bandwidth", e.bandwidth, low=0.0, low_open=True)
        _check_range("mega.go_explore", e.go_explore, low=0.0, high=1.0)
        _check_range("mega.initial_cutoff", e.initial_cutoff, high=0.0)
        _check_range("mega.cutoff_low", e.cutoff_low, low=0.0, high=1.0)
        _check_range("mega.cutoff_high", e.cutoff_high, low=0.0, high=1.0)
        if e.cutoff_low >= e.cutoff_high:
            raise ConfigError(f"mega.cutoff_low={e.cutoff_low} must be < "
                              f"mega.cutoff_high={e.cutoff_high}")

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (tuples as lists), suitable for YAML/JSON."""
        return _plain(dataclasses.asdict(self))


def resolve_maze(config: TrainConfig) -> TrainConfig:
    """``config`` with its ``maze`` read (a file path becomes the maze text) and ``env`` the
    maze's id, ``{family}-{name}`` or ``{family}-{name}-Far`` (:func:`gsrl.envs.presets.
    custom_maze_id`); unchanged without a maze.

    :raises ConfigError: a malformed maze (one line, with the row and column), or an env that
        is not a maze family
    """
    if not config.maze:
        return config
    from gsrl.envs.custom_maze import MazeError, load_maze, maze_text
    from gsrl.envs.presets import custom_maze_id

    try:
        layout = load_maze(config.maze)
        env = custom_maze_id(config.env, layout)
    except (MazeError, ValueError) as exc:
        raise ConfigError(str(exc)) from None
    return dataclasses.replace(config, env=env, maze=maze_text(layout))


def register_maze(config: TrainConfig) -> None:
    """Register ``config.maze`` as ``config.env`` for :func:`gsrl.envs.presets.get_preset`.

    :raises ConfigError: a malformed maze, or ``env`` is not the maze's id
    """
    from gsrl.envs.custom_maze import MazeError, load_maze
    from gsrl.envs.presets import custom_maze_id, register_custom_maze

    try:
        layout = load_maze(config.maze)
        expected = custom_maze_id(config.env, layout)
        if expected != config.env:
            raise ConfigError(f"env={config.env!r} with maze {layout.name!r}: the env id of a "
                              f"custom maze is {expected!r} (build_config and gsrl set it)")
        register_custom_maze(config.env, layout)
    except (MazeError, ValueError) as exc:
        if isinstance(exc, ConfigError):
            raise
        raise ConfigError(str(exc)) from None


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    return value


def _check_choice(name: str, value: str | None, allowed: tuple[str, ...]) -> None:
    """``value`` is one of ``allowed`` (``None``: unset, resolved later, not checked)."""
    if value is not None and value not in allowed:
        raise ConfigError(f"{name}={value!r} is not allowed; choose one of: {', '.join(allowed)}")


MAX_SEED = 2**32 - 1
"""largest seed numpy's legacy global seeding (and so SB3) accepts"""
MAX_THREADS = 1024
"""more torch threads than any CPU has cores (torch itself overflows at 2**31)"""
_INT64 = 2**63 - 1
_DEVICES = ("auto", "cpu", "cuda", "cuda:N", "mps")


def _show(value: Any) -> str:
    """``repr(value)`` on one line, shortened: for error messages."""
    text = " ".join(repr(value).split())
    return text if len(text) <= 60 else text[:57] + "..."


def _check_device(value: str) -> None:
    name, _, index = value.partition(":")
    ok = value in _DEVICES or (name == "cuda" and index.isdigit())
    if not ok:
        raise ConfigError(f"device={value!r} is not allowed; choose one of: {', '.join(_DEVICES)}")


def _check_types(obj: Any, prefix: str = "") -> None:
    """Every field of the dataclass ``obj`` (recursively: its sections) has its declared type.

    ``apply_overrides`` coerces what it is given; this catches values set directly in Python.
    """
    hints = typing.get_type_hints(type(obj))
    for f in dataclasses.fields(obj):
        key, value, tp = f"{prefix}{f.name}", getattr(obj, f.name), hints[f.name]
        if value is None and f.default is UNSET:   # unset: resolved later
            continue
        if dataclasses.is_dataclass(tp):
            assert isinstance(tp, type)
            if not isinstance(value, tp):
                raise ConfigError(f"{key}={_show(value)} must be a section of keys "
                                  f"({tp.__name__})")
            _check_types(value, f"{key}.")
        else:
            _check_type(key, value, tp)


def _check_type(key: str, value: Any, tp: Any) -> None:
    """One value against one annotation (int, float, str, bool, tuple[X, ...], X | None,
    Literal[...]); floats must be finite and integers fit in int64."""
    origin = get_origin(tp)
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        if value is None and len(args) < len(get_args(tp)):
            return
        first: ConfigError | None = None
        for arg in args:
            try:
                _check_type(key, value, arg)
                return
            except ConfigError as exc:
                first = first or exc
        assert first is not None
        raise first
    if origin is Literal:
        _check_choice(key, value, tuple(get_args(tp)))
    elif origin is tuple:
        if not isinstance(value, (tuple, list)):
            raise ConfigError(f"{key}={_show(value)} must be a list")
        for item in value:
            _check_type(key, item, get_args(tp)[0])
    elif tp is bool:
        if not isinstance(value, bool):
            raise ConfigError(f"{key}={_show(value)} must be true or false")
    elif tp is int:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise ConfigError(f"{key}={_show(value)} must be an integer")
        if not -_INT64 <= int(value) <= _INT64:
            raise ConfigError(f"{key}={_show(value)} is out of range; allowed: a 64-bit integer")
    elif tp is float:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise ConfigError(f"{key}={_show(value)} must be a number")
        if not math.isfinite(float(value)):
            raise ConfigError(f"{key}={_show(value)} must be a finite number")
    elif tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}={_show(value)} must be a string")


def _check_range(name: str, value: float | None, low: float | None = None,
                 high: float | None = None, low_open: bool = False,
                 high_open: bool = False) -> None:
    """``value`` lies in the range (``None``: unset, resolved later, not checked)."""
    if value is None:
        return
    if isinstance(value, float) and not math.isfinite(value):
        raise ConfigError(f"{name}={value} must be a finite number")
    bad_low = low is not None and (value <= low if low_open else value < low)
    bad_high = high is not None and (value >= high if high_open else value > high)
    if bad_low or bad_high:
        lo = "" if low is None else ("(" if low_open else "[") + f"{low}"
        hi = "" if high is None else f"{high}" + (")" if high_open else "]")
        if low is not None and high is not None:
            allowed = f"in {lo}, {hi}"
        elif low is not None:
            allowed = f"{'>' if low_open else '>='} {low}"
        else:
            allowed = f"{'<' if high_open else '<='} {high}"
        raise ConfigError(f"{name}={value} is out of range; allowed: {allowed}")


# --------------------------------------------------------------------------- building configs

def _field_types(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


def _coerce(key: str, value: Any, tp: Any) -> Any:
    """Convert ``value`` (from YAML or a ``--set`` string) to type ``tp`` or raise ConfigError."""
    origin = get_origin(tp)
    if origin is Literal:
        allowed = get_args(tp)
        if value not in allowed:
            raise ConfigError(f"{key}={value!r} is not allowed; choose one of: "
                              f"{', '.join(map(str, allowed))}")
        return value
    if origin in (typing.Union, types.UnionType):
        args = [a for a in get_args(tp) if a is not type(None)]
        if value is None or (isinstance(value, str) and value.lower() in ("none", "null")):
            return None
        return _coerce(key, value, args[0])
    if origin is tuple:
        (item_tp, *_rest) = get_args(tp)
        if isinstance(value, str):
            text = value.strip().strip("[]()")
            items: list[Any] = [v for v in text.replace(",", " ").split() if v]
        elif isinstance(value, (list, tuple)):
            items = list(value)
        else:
            raise ConfigError(f"{key}={value!r} must be a list")
        return tuple(_coerce(key, v, item_tp) for v in items)
    if tp is bool:
        if isinstance(value, bool):
            return value
        if isinstance(value, str) and value.lower() in ("true", "yes", "1", "on"):
            return True
        if isinstance(value, str) and value.lower() in ("false", "no", "0", "off"):
            return False
        raise ConfigError(f"{key}={value!r} must be true or false")
    if tp is int:
        if isinstance(value, bool):
            raise ConfigError(f"{key}={value!r} must be an integer")
        if isinstance(value, int):
            return value
        if isinstance(value, float) and value.is_integer():
            return int(value)
        if isinstance(value, str):
            try:
                as_float = float(value.replace("_", ""))
            except ValueError:
                raise ConfigError(f"{key}={value!r} must be an integer") from None
            if as_float.is_integer():
                return int(as_float)
        raise ConfigError(f"{key}={value!r} must be an integer")
    if tp is float:
        if isinstance(value, bool):
            raise ConfigError(f"{key}={value!r} must be a number")
        try:
            result = float(value)
        except (TypeError, ValueError):
            raise ConfigError(f"{key}={value!r} must be a number") from None
        if not math.isfinite(result):
            raise ConfigError(f"{key}={value!r} must be a finite number")
        return result
    if tp is str:
        if not isinstance(value, str):
            raise ConfigError(f"{key}={value!r} must be a string")
        return value
    raise ConfigError(f"{key}: unsupported type {tp}")  # pragma: no cover - programming error


REMOVED_KEYS: dict[str, tuple[float | None, str]] = {
    "gsrl.novelty": (0.0, "no measured gain, docs/results/archive/mechanisms_dev_2seeds; the "
                     "default ranks goals by gsrl.depth and drops missed ones with gsrl.give_up"),
    "gsrl.explored_quantile": (1.0, "no measured gain, never in a default; the default ranks "
                               "goals by gsrl.depth and drops missed ones with gsrl.give_up"),
    "gsrl.reach=value": (None, "no measured gain, docs/results/archive/mechanisms_dev_2seeds; "
                         "use gsrl.reach=hops, or --algo mega for MEGA's own value cutoff"),
}
"""Keys (or ``key=value`` settings) that were removed: the value that is what every run does
now (still read, and ignored, from the ``config.yaml`` of older runs; ``None``: none), and why
(docs/implementation_details.md names the commit that last had each)."""


def _removed(key: str, value: Any) -> str | None:
    """The one-line error for setting a removed key (:data:`REMOVED_KEYS`); ``None`` when
    ``key=value`` is not removed, or is a removed key at the value every run now has."""
    name = key if key in REMOVED_KEYS else f"{key}={value}"
    if name not in REMOVED_KEYS:
        return None
    same, why = REMOVED_KEYS[name]
    if same is not None:
        try:
            if float(value) == same:
                return None
        except (TypeError, ValueError):
            pass
    return f"{name} was removed ({why})"


def apply_overrides(config: Any, overrides: dict[str, Any], prefix: str = "") -> Any:
    """Return a copy of dataclass ``config`` with ``overrides`` (possibly nested dicts or dotted
    keys) applied and type-checked.

    :param config: a dataclass instance (e.g. :class:`TrainConfig`)
    :param overrides: ``{"steps": 1000, "dqn.exploration_fraction": "0.2"}`` or nested dicts
    :param prefix: dotted path of ``config`` inside the root config (for error messages)
    :raises ConfigError: unknown key or value of the wrong type
    """
    types_ = _field_types(type(config))
    unset_ok = {f.name: f.default is UNSET for f in dataclasses.fields(config)}
    changes: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for raw_key, value in overrides.items():
        if not isinstance(raw_key, str):
            raise ConfigError(f"{prefix}{raw_key!r}: keys must be strings")
        head, _, rest = raw_key.partition(".")
        full = f"{prefix}{head}"
        removed = None if rest else _removed(full, value)
        if removed is not None:
            raise ConfigError(removed)
        if head not in types_ and not rest and full in REMOVED_KEYS:
            continue   # a removed key at what every run does now (an older run's config.yaml)
        if head not in types_:
            known = ", ".join(sorted(types_))
            raise ConfigError(f"unknown config key {full!r}; known keys: {known}")
        tp = types_[head]
        if dataclasses.is_dataclass(tp):
            if rest:
                nested.setdefault(head, {})[rest] = value
            elif isinstance(value, dict):
                nested.setdefault(head, {}).update(value)
            else:
                raise ConfigError(f"{full} is a section; set its keys, e.g. {full}.<key>=...")
        elif rest:
            raise ConfigError(f"unknown config key {prefix}{raw_key!r}: {full} has no sub-keys")
        elif value is None and unset_ok[head]:   # empty: left to resolution
            changes[head] = None
        else:
            changes[head] = _coerce(full, value, tp)
    for head, sub in nested.items():
        changes[head] = apply_overrides(getattr(config, head), sub, prefix=f"{prefix}{head}.")
    return dataclasses.replace(config, **changes)


def parse_set_options(items: list[str]) -> dict[str, str]:
    """Parse ``["a=1", "b.c=x"]`` into ``{"a": "1", "b.c": "x"}``.

    :raises ConfigError: an item without ``=``
    """
    result: dict[str, str] = {}
    for item in items:
        key, sep, value = item.partition("=")
        if not sep or not key.strip():
            raise ConfigError(f"--set {item!r}: expected key=value")
        result[key.strip()] = value.strip()
    return result


def read_text_file(path: Path, what: str, error: type[Exception] = ConfigError) -> str:
    """The UTF-8 text of ``path``; a missing, unreadable or non-UTF-8 file raises ``error``
    with a one-line message naming ``what`` (e.g. ``"config file"``)."""
    if not path.is_file():
        raise error(f"{what} {str(path)!r} does not exist")
    try:
        return path.read_text(encoding="utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"{what} {str(path)!r} is not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise error(f"{what} {str(path)!r} cannot be read: {exc.strerror}") from None


def load_yaml(path: str | Path) -> dict[str, Any]:
    """Read a YAML mapping of config keys.

    :raises ConfigError: missing file, malformed YAML, or not a mapping
    """
    p = Path(path)
    text = read_text_file(p, "config file", ConfigError)
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        raise ConfigError(f"config file {str(p)!r} is not valid YAML: {first}") from None
    except RecursionError:
        raise ConfigError(f"config file {str(p)!r} is not valid YAML: nested too deeply"
                          ) from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"config file {str(p)!r} must hold a mapping of keys, "
                          f"not {type(data).__name__}")
    return data


def build_config(file: str | Path | None = None, sets: list[str] | None = None,
                 **fields: Any) -> TrainConfig:
    """Defaults, then the YAML ``file``, then explicit ``fields`` (CLI flags), then ``sets``;
    a ``maze`` is then read and ``env`` set to its id (:func:`resolve_maze`), and the keys left
    empty are filled from the GSRL variant and the env's recipe
    (:func:`gsrl.resolve.resolve_config`, the path every run takes).

    :param file: optional YAML config file
    :param sets: ``key=value`` strings (``--set``)
    :param fields: explicit values (``None`` values are ignored)
    :return: the validated, resolved :class:`TrainConfig`
    :raises ConfigError: a bad key or value, a malformed file, an unknown env
    """
    from gsrl.resolve import resolve_config

    return resolve_config(user_config(file, sets, **fields))


def user_config(file: str | Path | None = None, sets: list[str] | None = None,
                **fields: Any) -> TrainConfig:
    """What the user set, as :func:`build_config` layers it, with every key the user left
    out still empty (not resolved against the env).

    :raises ConfigError: a bad key or value, a malformed file
    """
    config = TrainConfig()
    if file is not None:
        config = apply_overrides(config, load_yaml(file))
    explicit = {k: v for k, v in fields.items() if v is not None}
    if explicit:
        config = apply_overrides(config, explicit)
    if sets:
        config = apply_overrides(config, parse_set_options(sets))
    return resolve_maze(config).validate()


def config_help() -> list[tuple[str, str, str]]:
    """``(key, default, help)`` for every config key, from the field docstrings' defaults
    (``(recipe)``: the env's recipe sets it, ``gsrl envs`` shows the recipes)."""
    rows: list[tuple[str, str, str]] = []
    docs = _field_docs()

    def walk(obj: Any, prefix: str) -> None:
        for f in dataclasses.fields(obj):
            value = getattr(obj, f.name)
            key = f"{prefix}{f.name}"
            if dataclasses.is_dataclass(value):
                walk(value, f"{key}.")
                continue
            if value is None and prefix == "gsrl.":    # the default variant's value
                shown = repr(GSRL_DEFAULTS[f.name])
            elif value is None:
                shown = "(recipe)"
            else:
                shown = repr(_plain(value))
            rows.append((key, shown, docs.get(key, "")))

    walk(TrainConfig(), "")
    return rows


def _field_docs() -> dict[str, str]:
    """Field help strings: the string literal under each field in this module's source."""
    import ast
    import inspect

    docs: dict[str, str] = {}
    tree = ast.parse(inspect.getsource(__import__(__name__, fromlist=["_"])))
    sections = {"TrainConfig": "", "DQNConfig": "dqn.", "GSRLConfig": "gsrl.",
                "CHERConfig": "cher.", "GoalGANConfig": "goalgan.", "MAPConfig": "map.",
                "MEGAConfig": "mega."}
    for node in tree.body:
        if isinstance(node, ast.ClassDef) and node.name in sections:
            body = node.body
            for a, b in itertools.pairwise(body):
                if (isinstance(a, ast.AnnAssign) and isinstance(a.target, ast.Name)
                        and isinstance(b, ast.Expr) and isinstance(b.value, ast.Constant)):
                    docs[sections[node.name] + a.target.id] = " ".join(str(b.value.value).split())
    return docs
