"""Tiny end-to-end GSRL runs: every ablation preset on the continuous and the discrete maze,
through the same code path as `gsrl train`."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest

from gsrl.config import VARIANTS, ConfigError, build_config
from gsrl.evaluate import evaluate_run
from gsrl.sb3.buffers import RelatedHerReplayBuffer
from gsrl.train import train

TINY = ["steps=800", "learning_starts=400", "gradient_steps=2", "batch_size=16",
        "eval_freq=800", "eval_episodes=1", "net_arch=16,16", "progress_bar=false",
        "gsrl.selector_steps=1",
        "buffer_size=20000"]


def _rows(run_dir: Path) -> list[dict[str, str]]:
    with open(run_dir / "progress.csv", newline="") as fh:
        return list(csv.DictReader(fh))


def _last(rows: list[dict[str, str]], key: str) -> float:
    values = [float(r[key]) for r in rows if r.get(key, "") != ""]
    assert values, f"{key} never logged"
    return values[-1]


# every variant on the continuous maze; on the discrete one (DQN) those that change which code
# runs there (groups, related sampling, the paper's method)
DISCRETE_VARIANTS = ("NOGroup", "NEIGH3", "RELATED", "paper")


@pytest.mark.parametrize(("variant", "env_id"),
                         [(v, "PointMaze-U") for v in VARIANTS]
                         + [(v, "GridMaze-U") for v in DISCRETE_VARIANTS])
def test_every_variant_runs_and_logs_the_map(variant: str, env_id: str, tmp_path: Path) -> None:
    config = build_config(None, [*TINY, f"env={env_id}", "algo=gsrl", f"gsrl.variant={variant}"])
    assert config.gsrl.n_groups == VARIANTS[variant].get("n_groups", 3)
    result = train(config, tmp_path / "run", echo=False)
    rows = _rows(result.run_dir)
    nodes, edges = _last(rows, "graph/nodes"), _last(rows, "graph/edges")
    assert 1 < nodes <= edges  # a connected walk: at least one edge per new node
    assert 0 < _last(rows, "graph/boundary") <= nodes
    groups = [float(r["goal/group"]) for r in rows if r.get("goal/group", "")]
    assert all(0 <= g <= config.gsrl.n_groups - 1 for g in groups)
    if config.gsrl.n_groups == 1:
        assert set(groups) == {0.0}
    buffer = result.model.replay_buffer
    assert isinstance(buffer, RelatedHerReplayBuffer)
    assert buffer.related_fraction == config.gsrl.related_fraction
    assert result.summary["total_timesteps"] == 800


def test_discretisation_presets_change_the_graph_resolution(tmp_path: Path) -> None:
    nodes = {}
    for k in (10, 30):
        config = build_config(None, [*TINY, "env=PointMaze-U", f"gsrl.variant=DISCRETE{k}",
                                     "seed=3"])
        result = train(config, tmp_path / f"k{k}", echo=False)
        nodes[k] = _last(_rows(result.run_dir), "graph/nodes")
    # the same random warm-up walk covers more, smaller cells at K = 30
    assert nodes[30] > nodes[10]


def test_a_gsrl_checkpoint_evaluates(tmp_path: Path) -> None:
    config = build_config(None, [*TINY, "env=PointMaze-U", "algo=gsrl"])
    run = train(config, tmp_path / "run", echo=False).run_dir
    result = evaluate_run(run, episodes=2, seed=5)
    assert result.episodes == 2 and result.success_rate in (0.0, 0.5, 1.0)
    assert result.mean_return <= 0.0  # sparse -1/0 rewards over a 500-step episode


def test_her_logs_a_passive_graph_with_the_same_discretiser(tmp_path: Path) -> None:
    config = build_config(None, [*TINY, "env=PointMaze-U", "algo=her"])
    result = train(config, tmp_path / "her", echo=False)
    rows = _rows(result.run_dir)
    assert _last(rows, "graph/nodes") > 1
    assert not any(r.get("goal/group", "") for r in rows)  # no GSRL goal choice
    assert not isinstance(result.model.replay_buffer, RelatedHerReplayBuffer)


def test_explicit_keys_beat_the_variant() -> None:
    c = build_config(None, ["gsrl.variant=NOGroup", "gsrl.n_groups=4"])
    assert c.gsrl.n_groups == 4
    c = build_config(None, ["gsrl.variant=ALL"])
    assert c.gsrl.related_fraction == 0.0 and c.gsrl.n_groups == 3
    assert np.isclose(build_config(None, ["gsrl.variant=DISCRETE30"]).gsrl.bins, 30)


def test_go_explore_is_wired_for_gsrl_only_when_asked(tmp_path: Path) -> None:
    from gsrl.baselines.mega import GoExploreWrapper

    for go, wired in ((0.0, False), (0.25, True)):
        config = build_config(None, [*TINY, "steps=400", "env=PointMaze-U", "algo=gsrl",
                                     f"gsrl.go_explore={go}"])
        model = train(config, tmp_path / f"go{go}", echo=False).model
        hook = getattr(model, "extra_random_prob", None)
        assert (hook is not None) == wired
        env = model.get_env().envs[0]
        chain = []
        while hasattr(env, "env"):
            chain.append(env)
            env = env.env
        explorers = [w for w in chain if isinstance(w, GoExploreWrapper)]
        assert len(explorers) == int(wired)
        if wired:  # 0.25 per step at the reached behaviour goal, capped at 1
            explorers[0].count = 3
            assert hook() == 0.75
            explorers[0].count = 5
            assert hook() == 1.0


def test_waypoints_train_and_evaluate_on_the_graph(tmp_path: Path) -> None:
    """gsrl.waypoint_hops wraps the training env; gsrl.eval_waypoints plans at evaluation too,
    in training and in `gsrl eval` (from the graph in the final checkpoint), with the training
    waypoints' keys where its own (gsrl.eval_*) are not set."""
    from gsrl.sb3.wrappers import WaypointWrapper

    config = build_config(None, [*TINY, "env=PointMaze-U-Far", "algo=gsrl",
                                 "gsrl.waypoint_hops=3", "gsrl.eval_waypoints=true",
                                 "gsrl.route_clearance=2", "gsrl.route_clearance_radius=2",
                                 "gsrl.eval_waypoint_hops=5"])
    assert (config.gsrl.eval_route_clearance, config.gsrl.eval_route_clearance_radius,
            config.gsrl.eval_waypoint_reach) == (2.0, 2, 0.0)   # the training keys'
    assert (config.gsrl.waypoint_hops, config.gsrl.eval_waypoint_hops) == (3, 5)
    result = train(config, tmp_path / "run", echo=False)
    rows = _rows(result.run_dir)
    assert _last(rows, "goal/waypoint_steps") > 0          # the far goal: waypoints shown
    env = result.model.get_env().envs[0]
    chain = []
    while hasattr(env, "env"):
        chain.append(env)
        env = env.env
    assert [(w.relabel_reward, w.clearance, w.radius, w.route.hops) for w in chain
            if isinstance(w, WaypointWrapper)] == [(True, 2.0, 2, 3)]
    from gsrl.evaluate import load_run

    loaded = load_run(result.run_dir)
    wrapped = loaded.eval_env.envs[0].env
    assert isinstance(wrapped, WaypointWrapper) and not wrapped.relabel_reward
    assert (wrapped.clearance, wrapped.radius, wrapped.route.hops) == (2.0, 2, 5)
    # evaluated with other test-time keys than the run's, as `gsrl eval --set` does
    other = load_run(result.run_dir, test_time={"gsrl.eval_route_clearance": "0",
                                                "gsrl.eval_waypoint_patience": "7",
                                                "gsrl.eval_waypoint_reach": "1.5",
                                                "gsrl.eval_waypoint_hops": "2"})
    replanned = other.eval_env.envs[0].env
    assert isinstance(replanned, WaypointWrapper)
    assert (replanned.clearance, replanned.patience, replanned.reach,
            replanned.route.hops) == (0.0, 7, 1.5, 2)
    assert wrapped.reach == 0.0
    for trained in ("gamma", "gsrl.route_clearance", "gsrl.waypoint_hops"):
        with pytest.raises(ConfigError, match="test-time keys"):   # what training used
            load_run(result.run_dir, test_time={trained: "1"})
    assert wrapped.feed.graph.n_nodes == _last(rows, "graph/nodes")
    # the policy alone is evaluated beside the planning evaluation, in the same rows
    evals = [r for r in rows if r.get("eval/success_rate", "") != ""]
    assert evals and all(r["eval_policy/success_rate"] != "" for r in evals)
    assert all(0.0 <= float(r["eval_policy/success_rate"]) <= 1.0 for r in evals)
    assert all(r.get("eval_policy/success_rate", "") == "" for r in rows if r not in evals)
    alone = load_run(result.run_dir, plan=False)   # gsrl eval --policy-only
    assert not isinstance(alone.eval_env.envs[0].env, WaypointWrapper)
    with pytest.raises(Exception, match="waypoint_hops"):
        build_config(None, ["gsrl.eval_waypoints=true", "gsrl.waypoint_hops=0"])


def test_eval_policy_alone_false_evaluates_once(tmp_path: Path) -> None:
    """The default plans at test time; eval_policy_alone=false drops the second evaluation."""
    config = build_config(None, [*TINY, "env=PointMaze-U-Far", "algo=gsrl",
                                 "eval_policy_alone=false"])
    assert config.gsrl.eval_waypoints   # the default: the route, test-time planning
    rows = _rows(train(config, tmp_path / "run", echo=False).run_dir)
    assert [r for r in rows if r.get("eval/success_rate", "") != ""]
    assert all(r.get("eval_policy/success_rate", "") == "" for r in rows)


def test_the_method_and_the_ablation_settings_are_separate_axes() -> None:
    """``gsrl.variant=deep`` names the default method; ``paper`` the paper's; an ablation
    setting (NEIGH3) changes its plain keys on either method and nothing else."""
    default, deep = build_config(None, []).gsrl, build_config(None, ["gsrl.variant=deep"]).gsrl
    deep.variant = default.variant
    assert deep == default and default.method == "default"
    paper = build_config(None, ["gsrl.method=paper"]).gsrl
    assert paper == build_config(None, ["gsrl.variant=paper"]).gsrl.__class__(
        **{**vars(build_config(None, ["gsrl.variant=paper"]).gsrl), "variant": ""})
    for base, sets in ((default, []), (paper, ["gsrl.method=paper"])):
        neigh = build_config(None, [*sets, "gsrl.variant=NEIGH3"]).gsrl
        changed = {k for k, v in vars(neigh).items() if vars(base)[k] != v}
        assert changed == {"variant", "group_mode"}
        assert (neigh.group_mode, neigh.n_groups) == ("neighbour", 3)


def test_batched_evaluation_plays_the_same_episodes_as_one_env_per_episode(
        tmp_path: Path) -> None:
    """eval_envs=3: the evaluation env holds 3 envs, each with its own test-time planner,
    seeded evaluation_seed(seed, EVAL_STREAM) + i; SB3's evaluate_policy plays one episode in
    each, visiting the same cells step by step as three one-env evaluations seeded the same way
    (DQN on the grid maze: argmax actions, so batching cannot change an action by rounding)."""
    from types import SimpleNamespace

    from stable_baselines3.common.evaluation import evaluate_policy

    from gsrl.evaluate import load_run
    from gsrl.proposers.parts import build_parts, parts_eval_wrapper
    from gsrl.sb3.callbacks import EVAL_STREAM, evaluation_seed
    from gsrl.sb3.wrappers import WaypointWrapper
    from gsrl.train import make_eval_env

    config = build_config(None, [*TINY, "env=GridMaze-U-Far", "algo=gsrl", "eval_envs=3",
                                 "eval_episodes=3"])
    result = train(config, tmp_path / "run", echo=False)
    evaluations = np.load(result.run_dir / "evaluations.npz")
    assert evaluations["results"].shape[1] == 3        # 3 episodes per evaluation
    feed = load_run(result.run_dir).eval_env.envs[0].env.feed   # the run's final graph
    planning = SimpleNamespace(eval_wrapper=parts_eval_wrapper(build_parts(config), feed))

    def play(env: object, episodes: int) -> dict[int, list[tuple[float, ...]]]:
        cells: dict[int, list[tuple[float, ...]]] = {}

        def record(local: dict, _: dict) -> None:
            if not local["done"]:
                ag = local["new_observations"]["achieved_goal"][local["i"]]
                cells.setdefault(local["i"], []).append(tuple(float(v) for v in ag))

        evaluate_policy(result.model, env, n_eval_episodes=episodes,  # type: ignore[arg-type]
                        deterministic=True, callback=record)
        return cells

    batched = make_eval_env(config, planning, n_envs=3)  # type: ignore[arg-type]
    wrappers = [e.env for e in batched.envs]
    assert all(isinstance(w, WaypointWrapper) for w in wrappers)
    assert len({id(w) for w in wrappers}) == 3
    together = play(batched, 3)
    for i in range(3):
        single = make_eval_env(config, planning)  # type: ignore[arg-type]
        single.seed(evaluation_seed(config.seed, EVAL_STREAM) + i)
        alone = play(single, 1)[0]
        assert len(alone) == len(together[i]) > 100
        assert alone == together[i], f"env {i}"
    assert any(len(set(c)) > 1 for c in together.values())   # the agent moves


def test_neighbouring_seeds_evaluate_on_different_tasks() -> None:
    """Seeds 0 and 1 draw their 10 evaluation envs' seeds apart: no start of seed 1's first
    evaluation is one of seed 0's (with ``seed + const + i`` 9 of the 10 would be), and the
    policy-alone evaluation's bases differ per seed, per step and from the main one."""
    from gsrl.sb3.callbacks import EVAL_STREAM, POLICY_EVAL_STREAM, evaluation_seed
    from gsrl.train import make_eval_env

    starts = []
    for seed in (0, 1):
        config = build_config(None, [*TINY, "env=PointMaze-U", f"seed={seed}"])
        env = make_eval_env(config, n_envs=10)
        starts.append({tuple(row) for row in np.round(env.reset()["observation"], 6)})
        env.close()
    assert len(starts[0]) == len(starts[1]) == 10     # the start noise differs per env
    assert not starts[0] & starts[1]
    bases = [evaluation_seed(s, EVAL_STREAM) for s in range(50)]
    bases += [evaluation_seed(s, POLICY_EVAL_STREAM, step) for s in range(50)
              for step in (5_000, 10_000, 15_000)]
    windows = {b + i for b in bases for i in range(10)}
    assert len(windows) == 10 * len(bases)               # no two evaluations share an env seed
    assert evaluation_seed(3, EVAL_STREAM) == evaluation_seed(3, EVAL_STREAM)
    with pytest.raises(ValueError, match="non-negative"):
        evaluation_seed(-1, EVAL_STREAM)


def test_eval_of_the_newest_checkpoint_acts_as_the_final_model(tmp_path: Path) -> None:
    """`gsrl eval --checkpoint`: the checkpoint a run writes when it ends holds its final
    networks, so the policy loaded from it acts exactly as the final model's (and not as a
    fresh agent's) on the same input, and its normaliser statistics are the final ones but for
    the last reset's observation (a checkpoint takes them at the episode's end); without the
    final model (a run still training) only --checkpoint evaluates the run, and without a
    checkpoint it is refused."""
    import shutil

    from gsrl.evaluate import load_run
    from gsrl.sb3.normalize import find_normaliser, normaliser_state
    from gsrl.train import build_agent

    config = build_config(None, [*TINY, "env=PointMaze-U-Far", "algo=gsrl", "normalize=true",
                                 "gsrl.waypoint_hops=3", "gsrl.eval_waypoints=true"])
    run_dir = train(config, tmp_path / "run", echo=False).run_dir
    final, from_ckpt = load_run(run_dir), load_run(run_dir, checkpoint=True)
    obs = final.eval_env.reset()

    def act(loaded) -> np.ndarray:
        return loaded.model.predict(obs, deterministic=True)[0]

    np.testing.assert_array_equal(act(final), act(from_ckpt))
    assert not np.array_equal(act(build_agent(config)), act(final))
    stats = [normaliser_state(find_normaliser(r.eval_env)) for r in (final, from_ckpt)]
    assert stats[0].keys() == stats[1].keys()
    for key in stats[0]:
        np.testing.assert_allclose(stats[1][key], stats[0][key], rtol=0.02, atol=1e-3)
    assert any(not np.array_equal(stats[1][k], stats[0][k]) for k in stats[0])

    unfinished = tmp_path / "unfinished"
    shutil.copytree(run_dir, unfinished)
    shutil.rmtree(unfinished / "model")          # what a run writes when it ends
    for name in ("model.zip", "normaliser.npz"):
        (unfinished / name).unlink(missing_ok=True)
    with pytest.raises(ConfigError, match="--checkpoint"):
        load_run(unfinished)
    np.testing.assert_array_equal(act(load_run(unfinished, checkpoint=True)), act(final))
    shutil.rmtree(unfinished / "checkpoints")
    with pytest.raises(ConfigError, match="checkpoint"):
        load_run(unfinished, checkpoint=True)


def test_eval_of_each_kept_checkpoint_uses_its_own_networks_and_graph(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    """`gsrl eval --checkpoints`: a run keeping 3 checkpoints is evaluated at each, oldest
    first; an older checkpoint acts with the networks it holds (not the final ones) and GSRL
    plans on the graph it holds (fewer nodes than the final graph); a directory that is not
    one of the run's checkpoints is refused."""
    from cli_helpers import gsrl_here
    from gsrl.evaluate import load_run, run_checkpoints
    from gsrl.sb3.checkpoint import load_checkpoint

    config = build_config(None, [*TINY, "steps=1600", "env=PointMaze-U-Far", "algo=gsrl",
                                 "checkpoint_every=400", "checkpoint_keep=3"])
    run_dir = train(config, tmp_path / "run", echo=False).run_dir
    kept = run_checkpoints(run_dir)
    steps = [step for step, _ in kept]
    assert len(kept) == 3 and steps == sorted(steps) and steps[-1] >= 1600
    oldest, final = load_run(run_dir, checkpoint=kept[0][1]), load_run(run_dir)
    obs = final.eval_env.reset()
    acted = [r.model.predict(obs, deterministic=True)[0] for r in (oldest, final)]
    assert not np.array_equal(*acted)
    ckpt = load_checkpoint(kept[0][1])
    try:
        held = ckpt.tensors["model"]["params"]["policy"]   # the checkpoint's own networks
        mine = oldest.model.policy.state_dict()
        assert held.keys() == mine.keys()
        for name, value in held.items():
            np.testing.assert_array_equal(mine[name].numpy(), value.numpy())
    finally:
        ckpt.close()
    graphs = [r.eval_env.envs[0].env.feed.graph.n_nodes for r in (oldest, final)]
    assert graphs[0] < graphs[1]
    with pytest.raises(ConfigError, match="not one of its checkpoints"):
        load_run(run_dir, checkpoint=tmp_path)

    p = gsrl_here(capsys, "eval", str(run_dir), "--checkpoints", "--episodes", "1")
    assert p.returncode == 0, p.stderr
    lines = p.stdout.splitlines()
    assert [line.split(":")[0] for line in lines] == [f"step {s}" for s in steps]
    assert all(" success_rate " in line and "over 1 episodes" in line for line in lines)
    p = gsrl_here(capsys, "eval", str(run_dir), "--checkpoints", "--checkpoint")
    assert p.returncode == 2 and "--checkpoints" in p.stderr
