"""Sweep summary maths on synthetic run directories: steps to a threshold, medians and ranges,
seeds that never reach a threshold, asymptotes, the exploration table, the written files.

``fake_run`` (also used by the sweep and plotting tests) writes what a finished run leaves
behind: ``progress.csv`` and ``summary.json``, from a hand-made evaluation curve.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from gsrl.summary import (
    aggregate_runs,
    asymptotic_success,
    collect_runs,
    curve_summary,
    exploration_counts,
    median_range,
    parse_run_name,
    read_exploration_curve,
    steps_to_threshold,
    write_sweep_summary,
)


def fake_run(sweep: Path, env: str, algo: str, seed: int, rates: Sequence[float],
             eval_every: int = 1000, seconds_per_step: float = 0.002,
             nodes_per_episode: float = 2.0, finished: bool = True,
             policy_rates: Sequence[float] | None = None) -> Path:
    """A run directory ``sweep/runs/{env}__{algo}__{seed}`` with an evaluation every
    ``eval_every`` steps at the given success ``rates`` (and, with ``policy_rates``, a
    policy-alone evaluation beside each) and a graph growing linearly
    (``nodes = 1 + nodes_per_episode * episode``, ``edges = 3 * nodes``; 200-step episodes)."""
    run = sweep / "runs" / f"{env}__{algo}__{seed}"
    run.mkdir(parents=True, exist_ok=True)
    keys = ["time/total_timesteps", "eval/success_rate", "rollout/episodes", "graph/nodes",
            "graph/edges"] + (["eval_policy/success_rate"] if policy_rates is not None else [])
    with open(run / "progress.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(keys)
        for i, rate in enumerate(rates, start=1):
            step = i * eval_every
            for sub in (step - eval_every // 2, step):  # a training row, then an eval row
                episode = sub // 200
                nodes = 1 + nodes_per_episode * episode
                alone = [] if policy_rates is None else [
                    policy_rates[i - 1] if sub == step else ""]
                writer.writerow([sub, rate if sub == step else "", episode, nodes, 3 * nodes,
                                 *alone])
    if finished:
        steps = np.arange(1, len(rates) + 1, dtype=float) * eval_every
        total = len(rates) * eval_every
        summary = {"env": env, "algo": algo, "seed": seed, "total_timesteps": total,
                   "wall_clock_seconds": seconds_per_step * total,
                   "seconds_per_env_step": seconds_per_step,
                   **curve_summary(steps, np.asarray(rates, dtype=float))}
        (run / "summary.json").write_text(json.dumps(summary))
    return run


def test_steps_to_threshold_and_curve_summary_by_hand() -> None:
    steps = np.array([1000.0, 2000, 3000, 4000])
    rates = np.array([0.0, 0.6, 0.4, 0.95])
    assert steps_to_threshold(steps, rates, 0.5) == 2000
    assert steps_to_threshold(steps, rates, 0.9) == 4000
    assert math.isnan(steps_to_threshold(steps, rates, 0.99))
    s = curve_summary(steps, rates)
    assert s["steps_to_0.5"] == 2000 and s["steps_to_0.9"] == 4000
    assert s["final_success"] == 0.95 and s["best_success"] == 0.95 and s["evaluations"] == 4
    assert asymptotic_success(rates) == pytest.approx((0.6 + 0.4 + 0.95) / 3)
    assert asymptotic_success(rates[:2]) == pytest.approx(0.3)  # fewer evals than 3
    assert math.isnan(asymptotic_success(np.zeros(0)))


def test_median_range_counts_never_as_later_than_everything() -> None:
    assert median_range([3000.0, 1000.0, 2000.0]) == (2000.0, 1000.0, 3000.0)
    # two of three seeds reached: the median is the slower of the two
    assert median_range([1000.0, 3000.0, math.inf]) == (3000.0, 1000.0, math.inf)
    # only one of three reached: the median is "never"
    assert median_range([1000.0, math.inf, math.inf])[0] == math.inf
    # an even count averages the middle two; with one inf in the middle it is inf
    assert median_range([1000.0, 2000.0, 4000.0, math.inf]) == (3000.0, 1000.0, math.inf)
    assert all(math.isnan(v) for v in median_range([]))
    assert median_range([math.nan, 5.0]) == (5.0, 5.0, 5.0)


def test_parse_run_name_keeps_variant_labels() -> None:
    assert parse_run_name("PointMaze-U__gsrl[NEIGH3]__2") == ("PointMaze-U", "gsrl[NEIGH3]", 2)
    assert parse_run_name("GridMaze-S-Far__her__10") == ("GridMaze-S-Far", "her", 10)


def _sweep(tmp_path: Path) -> Path:
    sweep = tmp_path / "sweep"
    # gsrl: every seed reaches 0.5; seeds 0 and 1 reach 0.9 (at 3k and 4k), seed 2 never does
    fake_run(sweep, "PointMaze-U", "gsrl", 0, [0.2, 0.6, 0.9, 1.0, 1.0])
    fake_run(sweep, "PointMaze-U", "gsrl", 1, [0.0, 0.5, 0.7, 0.9, 0.8], seconds_per_step=0.004)
    fake_run(sweep, "PointMaze-U", "gsrl", 2, [0.0, 0.0, 0.5, 0.6, 0.7], seconds_per_step=0.003)
    # her: one seed reaches 0.5 at 5k, the other never gets anywhere
    fake_run(sweep, "PointMaze-U", "her", 0, [0.0, 0.0, 0.0, 0.0, 0.5], nodes_per_episode=1.0)
    fake_run(sweep, "PointMaze-U", "her", 1, [0.0, 0.0, 0.0, 0.0, 0.0], nodes_per_episode=1.0)
    # an unfinished her run (no summary.json) and a failed one
    fake_run(sweep, "PointMaze-U", "her", 2, [0.0], finished=False)
    failed = sweep / "runs" / "PointMaze-U__cher__0"
    failed.mkdir(parents=True)
    (failed / "error.txt").write_text("algo='cher' is not allowed; choose one of: her, gsrl\n\n"
                                      "Traceback ...\n")
    return sweep


def test_aggregate_by_hand(tmp_path: Path) -> None:
    sweep = _sweep(tmp_path)
    runs = collect_runs(sweep)
    assert dict(zip(runs["run"], runs["status"], strict=True)) == {
        "PointMaze-U__cher__0": "failed", "PointMaze-U__gsrl__0": "finished",
        "PointMaze-U__gsrl__1": "finished", "PointMaze-U__gsrl__2": "finished",
        "PointMaze-U__her__0": "finished", "PointMaze-U__her__1": "finished",
        "PointMaze-U__her__2": "unfinished"}
    assert runs.set_index("run").loc["PointMaze-U__cher__0", "error"].startswith("algo='cher'")
    table = aggregate_runs(runs, envs=["PointMaze-U"], algos=["gsrl", "her", "cher"])
    assert list(table["algo"]) == ["gsrl", "her", "cher"]
    g = table.set_index("algo").loc["gsrl"]
    assert (g["seeds"], g["finished"], g["failed"]) == (3, 3, 0)
    # steps to 0.5: 2k, 2k, 3k -> median 2k, range 2k-3k, 3/3 reached
    assert (g["steps_to_0.5_median"], g["steps_to_0.5_min"], g["steps_to_0.5_max"]) == \
        (2000, 2000, 3000)
    assert g["steps_to_0.5_reached"] == 3
    # steps to 0.9: 3k, 4k, never -> median 4k, max inf, 2/3 reached
    assert (g["steps_to_0.9_median"], g["steps_to_0.9_max"], g["steps_to_0.9_reached"]) == \
        (4000, math.inf, 2)
    assert (g["final_success_median"], g["final_success_min"], g["final_success_max"]) == \
        (0.8, 0.7, 1.0)
    assert g["best_success_median"] == 0.9
    assert g["seconds_per_env_step_median"] == pytest.approx(0.003)
    # asymptote: per seed mean of the last 3 evals: 0.9667, 0.8, 0.6 -> mean, population std
    asym = [np.mean([0.9, 1.0, 1.0]), np.mean([0.7, 0.9, 0.8]), np.mean([0.5, 0.6, 0.7])]
    assert g["asymptotic_success_mean"] == pytest.approx(np.mean(asym))
    assert g["asymptotic_success_std"] == pytest.approx(np.std(asym))
    h = table.set_index("algo").loc["her"]
    assert (h["seeds"], h["finished"]) == (3, 2)  # the unfinished seed does not count
    # steps to 0.5: 5k and never -> the median of two is inf: not reached by half the seeds
    assert h["steps_to_0.5_median"] == math.inf and h["steps_to_0.5_reached"] == 1
    assert h["steps_to_0.5_min"] == 5000
    c = table.set_index("algo").loc["cher"]
    assert (c["seeds"], c["finished"], c["failed"]) == (1, 0, 1)
    assert math.isnan(c["final_success_median"])


def test_exploration_counts_interpolate_the_log_or_read_the_map(tmp_path: Path) -> None:
    run = fake_run(tmp_path, "PointMaze-U", "gsrl", 0, [0.0] * 10, nodes_per_episode=2.0)
    ep, _, _ = read_exploration_curve(run / "progress.csv")
    assert ep[0] == 2 and ep[-1] == 50 and np.all(np.diff(ep) > 0)
    counts = exploration_counts(run, (10, 25, 50, 100))
    assert counts[10] == (21.0, 63.0, "log") and counts[25] == (51.0, 153.0, "log")
    assert 100 not in counts  # beyond the log
    (run / "maps").mkdir()
    np.savez(run / "maps" / "episode_00010.npz", nodes=np.arange(7), edges=np.zeros((9, 2)))
    assert exploration_counts(run, (10,))[10] == (7.0, 9.0, "map")


def test_written_summary_files(tmp_path: Path) -> None:
    sweep = _sweep(tmp_path)
    (sweep / "sweep.json").write_text(json.dumps({"title": "toy", "envs": ["PointMaze-U"],
                                                  "algos": ["her", "gsrl", "cher"]}))
    csv_path, md_path = write_sweep_summary(sweep, exploration_episodes=(10, 20))
    table = pd.read_csv(csv_path)
    assert list(table["algo"]) == ["her", "gsrl", "cher"]  # the planned order
    assert table.set_index("algo").loc["her", "steps_to_0.5_median"] == math.inf  # "inf" in csv
    md = md_path.read_text()
    assert md.startswith("# toy")
    assert "| PointMaze-U | `gsrl` | 3/3 | 2k [2k–3k] 3/3 | 4k [3k–never] 2/3 |" in md
    assert "| PointMaze-U | `her` | 2/3 | never [5k–never] 1/2 |" in md
    assert "0/1 (1 failed)" in md
    assert "`PointMaze-U__cher__0`: failed: algo='cher' is not allowed" in md
    assert "`PointMaze-U__her__2`: unfinished" in md
    assert "## Exploration (App. F.5)" in md
    # gsrl grows 2 nodes per episode: 21 nodes at episode 10 for every seed
    assert "| PointMaze-U | `gsrl` | 10 | 3 | 21.0 ± 0.0 | 63.0 ± 0.0 | log |" in md
    assert (sweep / "runs.csv").is_file() and (sweep / "exploration.csv").is_file()


def test_runs_without_evaluation_are_na_not_never(tmp_path: Path) -> None:
    """A run whose budget was below eval_freq has no success metric at all; the
    tables say n/a (and leave it out of the counts), never "never" or 0."""
    sweep = tmp_path / "sweep"
    fake_run(sweep, "PointMaze-U", "her", 0, [])         # no evaluation logged
    fake_run(sweep, "PointMaze-U", "gsrl", 0, [])
    fake_run(sweep, "PointMaze-U", "gsrl", 1, [0.2, 0.6])  # one evaluated seed beside it
    runs = collect_runs(sweep).set_index("run")
    her = runs.loc["PointMaze-U__her__0"]
    assert her["status"] == "finished" and her["evaluations"] == 0
    for key in ("steps_to_0.5", "steps_to_0.9", "final_success", "best_success",
                "asymptotic_success"):
        assert math.isnan(her[key]), key
    table = aggregate_runs(collect_runs(sweep), algos=["gsrl", "her"]).set_index("algo")
    assert (table.loc["her", "finished"], table.loc["her", "evaluated"]) == (1, 0)
    assert (table.loc["gsrl", "finished"], table.loc["gsrl", "evaluated"]) == (2, 1)
    assert table.loc["gsrl", "steps_to_0.5_median"] == 2000  # the evaluated seed only
    assert table.loc["gsrl", "steps_to_0.9_median"] == math.inf
    _, md_path = write_sweep_summary(sweep)
    md = md_path.read_text()
    assert "| PointMaze-U | `her` | 1/1 (1 without evaluation) | n/a | n/a | n/a | n/a | n/a |" \
        in md, md
    assert "| PointMaze-U | `gsrl` | 2/2 (1 without evaluation) | 2k [2k–2k] 1/1 | " \
           "never [never–never] 0/1 | 0.60" in md, md
    assert "without evaluation* logged none" in md


def test_a_planning_run_gets_a_policy_alone_row(tmp_path: Path) -> None:
    """A run that logged ``eval_policy/success_rate`` (its evaluation plans at test time) is
    summarised twice: by its planning evaluation and, as "ALGO (policy alone)", by the policy
    alone; the exploration table counts its graph once."""
    for seed, alone in ((0, [0.0, 0.0, 1.0]), (1, [0.0, 0.0, 0.0])):
        run = fake_run(tmp_path, "E", "gsrl[route]", seed, [0.0, 1.0, 1.0])
        rows = list(csv.reader(open(run / "progress.csv", newline="")))
        rows[0].append("eval_policy/success_rate")
        evals = iter(alone)
        for row in rows[1:]:
            row.append(str(next(evals)) if row[1] != "" else "")
        with open(run / "progress.csv", "w", newline="") as fh:
            csv.writer(fh).writerows(rows)
    fake_run(tmp_path, "E", "her", 0, [0.0, 0.0, 1.0])
    runs = collect_runs(tmp_path)
    table = aggregate_runs(runs, algos=["gsrl[route]", "her"]).set_index("algo")
    assert list(table.index) == ["gsrl[route]", "gsrl[route] (policy alone)", "her"]
    assert table.loc["gsrl[route]", "steps_to_0.9_median"] == 2000.0
    alone = table.loc["gsrl[route] (policy alone)"]
    assert alone["steps_to_0.9_reached"] == 1 and alone["seeds"] == 2
    assert alone["steps_to_0.9_median"] == math.inf          # seed 1 never: median of 3k, inf
    assert alone["final_success_max"] == 1.0 and alone["final_success_min"] == 0.0
    from gsrl.summary import exploration_table

    exp = exploration_table(tmp_path, runs, episodes=(10,))   # each run's graph counted once
    assert sorted(exp["algo"]) == ["gsrl[route]", "her"]
