"""The run configuration's sections: :class:`TrainConfig` (every key of one run) with its DQN and
GSRL sections; the baselines' sections are in :mod:`gsrl.config.baselines`.

Each key is declared with its type, default, help and range (:func:`gsrl.config.schema.key`);
keys whose default is :data:`~gsrl.config.schema.UNSET` are filled from the env's recipe or the
GSRL method when the configuration is resolved (:func:`gsrl.resolve.resolve_config`). The
defaults are the paper's DDPG + HER settings (App. F.3) where the paper gives them.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Literal

from gsrl.config.baselines import CHERConfig, GoalGANConfig, MAPConfig, MEGAConfig
from gsrl.config.methods import VARIANT_METHOD, VARIANTS
from gsrl.config.schema import (
    MAX_SEED,
    MAX_THREADS,
    UNSET,
    ConfigError,
    key,
    plain,
    section,
    validate,
)

_DEVICES = ("auto", "cpu", "cuda", "cuda:N", "mps")


def _check_device(name: str, value: str) -> None:
    kind, _, index = value.partition(":")
    if not (value in _DEVICES or (kind == "cuda" and index.isdigit())):
        raise ConfigError(f"{name}={value!r} is not allowed; choose one of: {', '.join(_DEVICES)}")


@dataclass
class DQNConfig:
    """Settings used only by the DQN backbone (discrete actions)."""

    exploration_fraction: float = key(0.3, ge=0.0, le=1.0, help=
        "fraction of training over which epsilon decays linearly")
    exploration_initial_eps: float = key(1.0, ge=0.0, le=1.0, help=
        "initial epsilon of the epsilon-greedy behaviour policy")
    exploration_final_eps: float = key(0.05, ge=0.0, le=1.0, help=
        "final epsilon of the epsilon-greedy behaviour policy")
    target_update_interval: int = key(500, ge=1, help=
        "env steps between hard target-network updates")


@dataclass
class GSRLConfig:
    """Settings of GSRL's graph, groups, selector and related sampling (paper Sec. 3, F.3).

    Keys left empty take the value of ``variant``'s ablation setting, then of ``method``
    (:mod:`gsrl.config.methods`); :func:`gsrl.resolve.resolve_config` fills them in.
    """

    method: Literal["default", "paper"] = key(UNSET, help=
        "version of GSRL: default (the paper's algorithm plus the mechanisms beyond the paper "
        "below, measured better on far goals) or paper (Sec. 3 as written); empty = the "
        "variant's (paper for variant paper), else default")
    variant: Literal["", "NOGroup", "UNCERT2", "UNCERT3", "UNCERT4", "NEIGH3", "DISCRETE10",
                     "DISCRETE20", "DISCRETE30", "ALL", "RELATED", "paper", "deep"] = key(
        "", help=
        "a named ablation setting of the paper (Sec. 4), applied to the keys left empty: NOGroup, "
        "UNCERT2/3/4, NEIGH3 (group division), DISCRETE10/20/30 (K), ALL/RELATED (replay); "
        "paper / deep name the methods paper / default")
    bins: int = key(UNSET, ge=2, help=
        "K: uniform bins per goal dimension of the discretiser (F.3: 20)")
    group_mode: Literal["uncertain", "neighbour"] = key(UNSET, help=
        "boundary division: uncertain (UNCERT-N) or neighbour (NEIGH-N) (Sec. 3.1, Fig. 3)")
    n_groups: int = key(UNSET, ge=1, help=
        "N: number of groups (F.3: 3); 1 = NOGroup (the whole boundary)")
    max_degree: int = key(0, ge=-1, help=
        "|A| for continuous actions (Def. 1): 0 = the env preset's (3^d if it sets none: a cell "
        "and its 8 neighbours in 2-D); -1 = every cell one step can reach, "
        "(2*ceil(max_step/bin_width)+1)^d")
    related_fraction: float = key(UNSET, ge=0.0, le=1.0, help=
        "share of each batch drawn from related episodes (Eq. 7): 1 = the paper (RELATED), 0 = "
        "uniform replay (ALL; the default, measured better on the far-goal mazes)")
    related_anchor: Literal["last", "episode"] = key("last", help=
        "anchor of related sampling after an episode: last (its final cell, the current state s "
        "of Eq. 7) or episode (every cell it visited)")
    selector_lr: float = key(1e-3, gt=0.0, help=
        "Adam learning rate of the group selector (F.3: 1e-3)")
    selector_l2: float = key(1e-4, ge=0.0, help=
        "alpha: L2 weight of the selector loss (Eq. 5)")
    selector_embed_dim: int = key(32, ge=1, help=
        "d: width of the learned group embedding F (Eq. 2)")
    selector_hidden: int = key(64, ge=1, help=
        "hidden units of the selector's ReLU MLP (Eq. 3)")
    selector_buffer: int = key(256, ge=1, help=
        "hindsight labels kept for selector training (FIFO)")
    selector_batch: int = key(32, ge=1, help=
        "labels per selector gradient step")
    selector_steps: int = key(4, ge=0, help=
        "selector gradient steps after each new label (Alg. 1 line 18)")
    epsilon_labels: int = key(50, ge=1, help=
        "labels over which the selector's epsilon-greedy decays from 1 to 0.05")
    certainty: Literal["degree", "good_turing"] = key(UNSET, help=
        "beyond the paper: degree (Def. 1: out-degree / distinct actions, the paper) or "
        "good_turing (uncertainty = round(|A| * share of successors seen once))")
    last_candidate: Literal["always", "boundary"] = key(UNSET, help=
        "beyond the paper: s_last is a goal candidate always (the paper) or only while on the "
        "boundary (boundary)")
    go_explore: float = key(UNSET, ge=0.0, le=1.0, help=
        "beyond the paper: extra random-action probability per step at the reached behaviour goal "
        "(MEGA's go-explore: 0.1); 0 = the paper")
    stuck_explore: int = key(UNSET, ge=0, help=
        "beyond the paper: after this many training episodes in a row that reached their "
        "behaviour goal at no step (k), add random actions: (n - k + 1) / k extra probability "
        "after n >= k misses, until a goal is reached; 0 = never (the paper)")
    reach: Literal["none", "hops"] = key(UNSET, help=
        "beyond the paper: goal candidates only where reachable from the start: none (the paper) "
        "or hops (graph hops from the start <= H, H x1.5 or /1.5 per 10 behaviour-goal "
        "outcomes, from reach_hops)")
    reach_hops: int = key(10, ge=1, help=
        "starting hop radius H of reach=hops")
    target_share: float = key(UNSET, ge=0.0, le=1.0, help=
        "beyond the paper: probability that an episode's behaviour goal is the real target g* "
        "itself, once g*'s cell is a graph node (it has been reached); 0 = always Eq. (4)")
    target_share_unmapped: float = key(UNSET, ge=0.0, le=1.0, help=
        "beyond the paper: the same probability while g*'s cell is not yet a graph node (HER "
        "pursues g* in every episode from the first); 0 = explore until g* is reached")
    give_up: int = key(UNSET, ge=0, help=
        "beyond the paper: a goal cell missed this many episodes in a row ranks below every other "
        "candidate until it is reached again; 0 = never (the paper)")
    depth: float = key(UNSET, ge=0.0, help=
        "beyond the paper: goal score + depth * hops(s_0 -> g), the graph's hop count from the "
        "episode's start (deeper along recorded transitions beats straight-line value); 0 = Eq. "
        "(4)")
    waypoint_hops: int = key(UNSET, ge=0, help=
        "beyond the paper: while the behaviour goal is more than this many graph hops ahead, the "
        "policy is given the cell this many hops ahead on the graph's shortest path to it; 0 = "
        "the behaviour goal itself (the paper)")
    waypoints_to_target: bool = key(UNSET, help=
        "beyond the paper, with waypoint_hops > 0: also give waypoints on episodes whose "
        "behaviour goal is the real target (target_share); false = those episodes act for the "
        "target itself")
    target_route: bool = key(UNSET, help=
        "beyond the paper, with waypoint_hops > 0: episodes whose behaviour goal is the real "
        "target follow the graph's waypoints too, but their transitions are stored for the real "
        "target (its goal and reward), so the replay holds the route labelled with g*; false = "
        "as waypoints_to_target says")
    eval_waypoint_patience: int = key(UNSET, ge=0, help=
        "with eval_waypoints: a waypoint not reached in this many steps ends test-time planning "
        "for the episode (the policy then acts for the target itself); 0 = no limit")
    route_clearance: float = key(0.0, ge=0.0, help=
        "beyond the paper, with waypoint_hops > 0: the training waypoints' route is the map's "
        "cheapest way, a cell costing 1 + this x the share of its grid neighbours not on the "
        "map, so it keeps off the cells along walls; 0 = the fewest hops")
    route_clearance_radius: int = key(1, ge=1, help=
        "with route_clearance: the neighbours counted are the cells within this many cells in "
        "every dimension (1: the 3^d - 1 adjacent ones; about half a corridor's width in cells "
        "keeps the route on its centre line)")
    waypoint_reach: float = key(0.0, ge=0.0, help=
        "beyond the paper, with waypoint_hops > 0: the training waypoints are fixed when the "
        "episode starts, each passed once the achieved goal is within this "
        "distance of it (goal units), the next waypoint_hops further along the route, as a "
        "landmark planner hands them out; 0 = a waypoint is passed once the agent's cell is as "
        "near the goal on the graph as its own")
    eval_waypoints: bool = key(UNSET, help=
        "beyond the paper: evaluation plans on the graph too (test-time waypoints towards the "
        "real target, as MAP plans at test time; needs eval_waypoint_hops > 0); false = the "
        "policy alone")
    eval_waypoint_hops: int = key(UNSET, ge=0, help=
        "with eval_waypoints: the test-time planner's waypoint_hops; empty = the env recipe's "
        "if it has one (`gsrl envs ENV`), else waypoint_hops")
    eval_route_clearance: float = key(UNSET, ge=0.0, help=
        "with eval_waypoints: the test-time planner's route_clearance; empty = the env "
        "recipe's if it has one, else route_clearance")
    eval_route_clearance_radius: int = key(UNSET, ge=1, help=
        "with eval_waypoints: the test-time planner's route_clearance_radius; empty = the env "
        "recipe's if it has one, else route_clearance_radius")
    eval_waypoint_reach: float = key(UNSET, ge=0.0, help=
        "with eval_waypoints: the test-time planner's waypoint_reach; empty = the env recipe's "
        "if it has one, else waypoint_reach")

    def check(self) -> None:
        """Rules tying GSRL keys together."""
        hops = self.eval_waypoint_hops
        if hops is None:
            hops = self.waypoint_hops
        if self.eval_waypoints and hops is not None and hops < 1:
            which = "waypoint_hops" if self.eval_waypoint_hops is None else "eval_waypoint_hops"
            raise ConfigError(f"gsrl.eval_waypoints=true needs gsrl.{which} >= 1 (the "
                              "test-time waypoints' spacing), got 0")
        if self.target_route and self.waypoint_hops is not None and self.waypoint_hops < 1:
            raise ConfigError("gsrl.target_route=true needs gsrl.waypoint_hops >= 1 (the "
                              "waypoints it follows), got 0")

    def method_of(self) -> str:
        """The method this section runs: ``method``, else the one ``variant`` names, else
        ``default``."""
        return self.method or VARIANT_METHOD.get(self.variant, "default")

    def variant_keys(self) -> dict[str, Any]:
        """The keys ``variant`` sets (none without one)."""
        return dict(VARIANTS.get(self.variant, {}))


@dataclass
class TrainConfig:
    """Everything one training run needs (CleanRL style: one field, one line of help)."""

    env: str = key("PointMaze-U", help=
        "environment id (see `gsrl envs`)")
    maze: str = key("", help=
        "a custom maze for env PointMaze, PointMaze-Far, GridMaze or GridMaze-Far: a file path or "
        "the maze text (# wall, . free, S start, G goal; docs/configuration.md, 'Your own "
        "maze'); the run records the text and trains on env {family}-{maze name}(-Far)")
    train_episode_steps: int = key(UNSET, ge=0, help=
        "steps per training episode; empty = the env's recipe (F.2: 200; FetchPush: 50)")
    eval_episode_steps: int = key(UNSET, ge=0, help=
        "steps per evaluation episode (success at the last); empty = the env's recipe (F.2: 500)")
    algo: Literal["her", "gsrl", "cher", "goalgan", "map", "mega"] = key("gsrl", help=
        "method: gsrl (the paper's GSRL plus the mechanisms beyond the paper of "
        "gsrl.method=default; gsrl.method=paper: the paper's alone), her (DDPG/DQN + HER "
        "alone), or a baseline: cher, goalgan, map, mega")
    backbone: Literal["auto", "ddpg", "td3", "sac", "dqn"] = key("auto", help=
        "off-policy learner: auto (ddpg: continuous, dqn: discrete actions), ddpg, td3, sac, dqn")
    steps: int = key(UNSET, ge=1, help=
        "total environment steps; empty = the env's recipe (mazes: 100k; FetchPush: 500k)")
    seed: int = key(0, ge=0, le=MAX_SEED, help=
        "random seed (numpy, torch, envs)")
    recipe: Literal["default", "paper"] = key("default", help=
        "the env's training recipe the keys left empty come from (`gsrl envs` lists them): "
        "default (the settings measured to learn on that env here) or paper (App. F.2/F.3)")
    learning_rate: float = key(UNSET, gt=0.0, help=
        "Adam learning rate of actor and critic (F.3: 5e-4; FetchPush: 1e-3)")
    net_arch: tuple[int, ...] = key((256, 256, 256), item_ge=1, nonempty=True, help=
        "hidden layers of actor and critic, ReLU (F.3: 3 x 256)")
    batch_size: int = key(UNSET, ge=1, help=
        "minibatch size (F.3: 256; FetchPush: 512)")
    gamma: float = key(UNSET, gt=0.0, le=1.0, help=
        "discount factor (the HER benchmark's 0.98)")
    tau: float = key(UNSET, gt=0.0, le=1.0, help=
        "soft target update rate, 1 - polyak (F.3: polyak 0.98; FetchPush: 0.0125)")
    target_update: Literal["step", "phase"] = key(UNSET, help=
        "when DDPG/TD3's target networks move by tau: step (after every gradient step, SB3) or "
        "phase (once after each episode's gradient steps, the HER code's update_target_net)")
    buffer_size: int = key(1_000_000, ge=1, help=
        "replay buffer capacity in transitions (HER benchmark: 1e6)")
    learning_starts: int = key(1000, ge=0, help=
        "env steps of uniformly random actions before learning starts (>= one episode)")
    gradient_steps: int = key(UNSET, ge=-1, help=
        "gradient steps after each collected episode (F.3: 50 batches per trajectory; FetchPush: "
        "10 per 50-step episode); -1 = as many as the episode's env steps (SB3's -1), so an "
        "episode that ends early gets fewer")
    action_noise: float = key(UNSET, ge=0.0, help=
        "std of additive Gaussian action noise, in units of the action range (F.3: 0.2)")
    random_action_prob: float = key(UNSET, ge=0.0, le=1.0, help=
        "probability of a uniformly random action (F.3: 0.2; FetchPush: 0.3)")
    normalize: bool | None = key(None, help=
        "running mean/std normalisation of observations and goals before the networks (HER "
        "benchmark; achieved and desired goals share one statistic); empty = the env's recipe: on "
        "for the MuJoCo tasks and other envs, off for the built-in point and grid mazes, where it "
        "measured slower (docs/results/backbone_ufar)")
    input_scale: Literal["none", "bounds"] = key("none", help=
        "what the networks see of observations and goals: none (raw values) or bounds (every "
        "dimension with finite env bounds mapped to [-1, 1] by a fixed affine map, so mazes of "
        "every size look alike; not with normalize)")
    normalize_clip: float = key(5.0, gt=0.0, help=
        "normalised inputs are clipped to +- this (HER benchmark: 5)")
    target_clip: bool | None = key(None, help=
        "clip DDPG/TD3's TD target to the return range the rewards allow, [-1/(1-gamma), 0] for "
        "-1/0 rewards (HER benchmark's clip_return); empty = the env's recipe, as for normalize")
    action_l2: float | None = key(None, ge=0.0, help=
        "weight of the L2 penalty on the actor's (scaled) actions in DDPG/TD3's actor loss (HER "
        "benchmark: 1.0; 0 = off); empty = the env's recipe, as for normalize")
    action_preact_l2: float = key(0.0, ge=0.0, help=
        "beyond the paper and HER: weight of an L2 penalty on the actor's pre-tanh outputs in "
        "DDPG/TD3's actor loss, which keeps the actor out of tanh saturation, where its "
        "gradient vanishes (rlkit's policy_pre_activation_weight); 0 = off")
    action_preact_margin: float = key(0.0, ge=0.0, help=
        "beyond the paper: action_preact_l2 penalises only the part of a pre-tanh output's "
        "magnitude beyond this margin, so actions up to tanh(margin) cost nothing (0 = the "
        "whole output)")
    action_preact_when: Literal["always", "collapsed"] = key("always", help=
        "beyond the paper: when action_preact_l2 applies: always, or only on the updates whose "
        "batch of actions is one saturated action whatever the state and goal (a collapsed "
        "actor: mean |a| > 0.9 and the actions' spread over the batch, std averaged over the "
        "action dimensions, < 0.1); a healthy actor's update is then SB3's")
    n_sampled_goal: int = key(4, ge=1, help=
        "HER virtual goals per real transition (4 -> relabel probability 0.8, F.3)")
    goal_selection_strategy: Literal["future", "final", "episode"] = key("future", help=
        "HER relabelling strategy: future, final, episode")
    target_relabel: float = key(0.0, ge=0.0, le=1.0, help=
        "beyond the paper: share of HER's relabelling goals replaced by the transition's own "
        "target (the env's goal of its episode, which behaviour goals hide from the replay), its "
        "reward recomputed; 0 = SB3's HER")
    reward_radius: float = key(UNSET, ge=0.0, help=
        "radius of the sparse training reward, HER's relabelled rewards included, when it "
        "should differ from the success radius (which evaluation and success keep): MAP and "
        "PIG train AntMaze with 0.1 and judge success within 2.5; 0 = the env's own (needs an "
        "env with a reward_threshold attribute: the built-in mazes and AntMaze)")
    behaviour_radius: float = key(UNSET, ge=0.0, help=
        "radius within which a behaviour goal other than the env's target counts as reached "
        "(goal/reached, go-explore, give-up, the selector's labels), ||ag - g|| < radius; 0 = "
        "the env's own success test. AntMaze's map-boundary goals lie inside its 2.5 success "
        "radius of the start, so each was 'reached' at step 1 and GSRL's ant never moved")
    absorbing_terminals: bool = key(UNSET, help=
        "DDPG/TD3: a terminal next state is absorbing, worth its reward forever (r / (1 - "
        "gamma) for the same goal), not 0, which for -1/0 goal rewards is the best value there "
        "is; for envs that terminate where the agent can never leave (AntMaze's "
        "end_upside_down=terminate); false = SB3's target")
    value_bound: Literal["none", "map"] = key("none", help=
        "beyond the paper: map = clip DDPG/TD3's TD targets to the value the transition graph "
        "allows, r + gamma * V_max(s', g) with V_max from the graph hops between the cells of "
        "s' and g (no bound where the map has no route); none = off")
    value_bound_slack: int = key(1, ge=0, help=
        "hops of leeway of value_bound=map (for where in its cell a state lies and the success "
        "radius): a goal h hops away is bounded as if max(0, h - slack) steps away")
    imitation: float = key(0.0, ge=0.0, help=
        "beyond the paper: weight of goal-conditioned behaviour cloning in DDPG/TD3's actor "
        "loss, mean ||pi(s, g) - a||^2 over the batch rows HER relabelled (g was reached later "
        "in the same episode, so a is a step of a route to g); 0 = off")
    imitation_filter: Literal["q", "none"] = key("q", help=
        "which relabelled rows imitation clones: q = only where the critic values the stored "
        "action above the actor's (Nair et al. 2018's Q-filter); none = all")
    dqn: DQNConfig = section(DQNConfig, "DQN-only settings")
    gsrl: GSRLConfig = section(GSRLConfig, "GSRL-only settings")
    cher: CHERConfig = section(CHERConfig, "CHER-only settings")
    goalgan: GoalGANConfig = section(GoalGANConfig, "GoalGAN-only settings")
    map: MAPConfig = section(MAPConfig, "MAP-only settings")
    mega: MEGAConfig = section(MEGAConfig, "MEGA-only settings")
    graph_stats: bool = key(True, help=
        "log graph/nodes, graph/edges, graph/boundary for every algo (HER: a passive graph)")
    goal_low: tuple[float, ...] = key((), help=
        "lower goal-space bounds of the discretiser (and GoalGAN), one per goal dimension; empty "
        "= the env preset's (needed for envs whose bounds gsrl cannot infer)")
    goal_high: tuple[float, ...] = key((), help=
        "upper goal-space bounds, with goal_low")
    eval_freq: int = key(UNSET, ge=1, help=
        "env steps between evaluations on the evaluation goal; empty = the env's recipe")
    eval_episodes: int = key(10, ge=1, help=
        "episodes per evaluation (deterministic actions, success at the last step)")
    eval_envs: int = key(10, ge=1, help=
        "an evaluation plays its episodes side by side in min(eval_envs, eval_episodes) envs, one "
        "batched forward pass per step; 1 = one after another")
    eval_policy_alone: bool = key(True, help=
        "a run that plans at test time (map.eval_planner, gsrl.eval_waypoints) also evaluates the "
        "policy alone at each evaluation (eval_policy/success_rate); false skips it (one "
        "evaluation per eval_freq instead of two)")
    threads: int = key(2, ge=1, le=MAX_THREADS, help=
        "torch CPU threads for this run (2 measured 1.56x faster than 1 for one DDPG run on 2 "
        "cores; use 1 per run when several runs share the machine)")
    map_episodes: tuple[int, ...] = key((10, 50, 100), item_ge=1, help=
        "GSRL: training episodes at which to save the map (graph, boundary, groups, goal)")
    progress_bar: bool = key(True, help=
        "show a progress bar while training")
    checkpoint_every: int = key(UNSET, ge=0, help=
        "env steps between checkpoints for --resume (taken at the next episode end; 0: only on "
        "SIGINT/SIGTERM); empty = the env's recipe")
    checkpoint_keep: int = key(2, ge=1, help=
        "checkpoints kept in RUN_DIR/checkpoints (older ones are deleted)")
    device: str = key("cpu", check=_check_device, help=
        "torch device")


    def validate(self) -> TrainConfig:
        """Check every key's type and range (floats finite, integers within int64) and the
        rules tying keys together; empty keys are not checked.

        :raises ConfigError: the first bad value, in one line
        """
        validate(self)
        return self

    def check(self) -> None:
        """Rules tying top-level keys together (called by :func:`~gsrl.config.schema.validate`)."""
        if self.target_update == "phase" and self.backbone in ("sac", "dqn"):
            raise ConfigError(f"target_update=phase needs backbone ddpg or td3 (got "
                              f"{self.backbone}: SB3's own update)")
        if self.input_scale == "bounds" and self.normalize:
            raise ConfigError("input_scale=bounds and normalize=true both rescale the networks' "
                              "inputs; choose one (normalize=false, or input_scale=none)")
        if len(self.goal_low) != len(self.goal_high):
            raise ConfigError(f"goal_low={list(self.goal_low)} and goal_high="
                              f"{list(self.goal_high)} need the same number of values")
        if any(not (math.isfinite(lo) and math.isfinite(hi) and lo < hi)
               for lo, hi in zip(self.goal_low, self.goal_high, strict=True)):
            raise ConfigError(f"goal_low={list(self.goal_low)} must be < goal_high="
                              f"{list(self.goal_high)} (finite) in every dimension")

    def to_dict(self) -> dict[str, Any]:
        """Plain nested dict (tuples as lists), suitable for YAML/JSON."""
        return plain(dataclasses.asdict(self))
