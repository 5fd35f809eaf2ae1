"""Learning-curve arithmetic on logged files (no agent code): steps to a success threshold,
final, best and asymptotic success of one run, and the per-(env, algo) tables of a sweep.

Statistics of a sweep (``summary.csv`` / ``summary.md``, see :func:`write_sweep_summary`):

- **steps to 0.5 / 0.9**: per seed, the first evaluated env step with success ``>= thr``;
  a seed that never gets there counts as ``+inf`` (censored: "later than the budget"). The
  table gives the **median** over seeds and the **min-max range** as the spread, plus how many
  seeds reached the threshold. With ``+inf`` values the median is ``inf`` ("never") as soon as
  half the seeds or more never got there; ``summary.csv`` writes ``inf``.
- **final / best success**, **wall-clock per env step**: median and min-max over seeds.
- **asymptotic success**: per seed, the mean of its last :data:`ASYMPTOTE_EVALS` evaluations;
  the table gives mean ± std over seeds (the paper's Table 1 format), and the learning-curve
  plots draw it as the dashed line.
- a finished run that logged **no evaluation** (its budget was below ``eval_freq``) has no
  success metric: its cells are ``n/a``, it is left out of the success statistics and the
  ``n/k`` counts, and the seeds column says how many such runs there are.

Min-max rather than IQR because sweeps here have 2-10 seeds: the range shows every seed, is
defined with censored (``inf``) values, and needs no interpolation between 3 points.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

EVAL_KEY = "eval/success_rate"
POLICY_EVAL_KEY = "eval_policy/success_rate"
"""The policy alone, logged beside a test-time planner's evaluation (MAP, gsrl.eval_waypoints)."""
POLICY_SUFFIX = " (policy alone)"
"""Algo label suffix of the sweep-table rows made from :data:`POLICY_EVAL_KEY`."""
STEP_KEY = "time/total_timesteps"
EPISODE_KEY = "rollout/episodes"
NODES_KEY = "graph/nodes"
EDGES_KEY = "graph/edges"

ASYMPTOTE_EVALS = 3
"""Evaluations averaged for a run's asymptotic success (its last ones)."""

THRESHOLDS = (0.5, 0.9)
"""Success thresholds of the sweep tables."""

RUNS_SUBDIR = "runs"
"""Run directories of a sweep live in ``DIR/runs/{env}__{algo}__{seed}``."""


# ------------------------------------------------------------------------------ one run

def read_eval_curve(progress_csv: str | Path, key: str = EVAL_KEY
                    ) -> tuple[np.ndarray, np.ndarray]:
    """Evaluation rows of an SB3 ``progress.csv``: ``(env steps, success rate)``, sorted.

    :param progress_csv: path to the file
    :param key: the success column (:data:`POLICY_EVAL_KEY`: the policy alone of a run that
        plans at test time)
    :return: two float arrays of equal length (empty if no evaluation was logged)
    """
    steps: list[float] = []
    rates: list[float] = []
    with open(progress_csv, newline="") as fh:
        for row in csv.DictReader(fh):
            rate, step = row.get(key, ""), row.get(STEP_KEY, "")
            if rate not in ("", None) and step not in ("", None):
                steps.append(float(step))
                rates.append(float(rate))
    order = np.argsort(steps, kind="stable")
    return np.asarray(steps)[order], np.asarray(rates)[order]


def read_exploration_curve(progress_csv: str | Path
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(episodes, graph nodes, graph edges)`` rows of a ``progress.csv`` (App. F.5).

    Rows without all three keys are skipped; repeated episode counts keep the last row.

    :param progress_csv: path to the file
    :return: three float arrays sorted by episode (empty if the run logged no graph)
    """
    try:
        frame = pd.read_csv(progress_csv, usecols=lambda c: c in (EPISODE_KEY, NODES_KEY,
                                                                  EDGES_KEY))
    except (pd.errors.EmptyDataError, FileNotFoundError):
        frame = pd.DataFrame()
    if not {EPISODE_KEY, NODES_KEY, EDGES_KEY} <= set(frame.columns):
        empty = np.zeros(0)
        return empty, empty, empty
    frame = frame.dropna().drop_duplicates(EPISODE_KEY, keep="last").sort_values(EPISODE_KEY)
    return (frame[EPISODE_KEY].to_numpy(float), frame[NODES_KEY].to_numpy(float),
            frame[EDGES_KEY].to_numpy(float))


def steps_to_threshold(steps: np.ndarray, rates: np.ndarray, threshold: float) -> float:
    """First logged env step at which the success rate is ``>= threshold``; NaN if never.

    >>> steps_to_threshold(np.array([10, 20, 30]), np.array([0.1, 0.6, 0.4]), 0.5)
    20.0
    """
    hit = np.flatnonzero(np.asarray(rates) >= threshold)
    return float(steps[hit[0]]) if hit.size else math.nan


def asymptotic_success(rates: np.ndarray, last: int = ASYMPTOTE_EVALS) -> float:
    """Mean of the last ``last`` evaluations (fewer if fewer were logged); NaN if none.

    >>> asymptotic_success(np.array([0.0, 0.5, 0.9, 1.0, 0.8]))
    0.9
    """
    rates = np.asarray(rates, dtype=float)
    return float(np.round(rates[-last:].mean(), 12)) if rates.size else math.nan


def curve_summary(steps: np.ndarray, rates: np.ndarray,
                  thresholds: tuple[float, ...] = (0.5, 0.8, 0.9)
                  ) -> dict[str, float | int | None]:
    """``steps_to_<thr>``, ``final_success``, ``best_success`` and ``evaluations``.

    NaN (threshold never reached, or no evaluation) is written as ``None`` so the result is
    valid JSON.
    """
    out: dict[str, float | None] = {}
    for thr in thresholds:
        out[f"steps_to_{thr:g}"] = steps_to_threshold(steps, rates, thr)
    out["final_success"] = float(rates[-1]) if len(rates) else math.nan
    out["best_success"] = float(np.max(rates)) if len(rates) else math.nan
    result: dict[str, float | int | None] = {
        k: (None if (v is not None and math.isnan(v)) else v) for k, v in out.items()}
    result["evaluations"] = len(rates)
    return result


# ------------------------------------------------------------------------------ statistics

def median_range(values: Iterable[float]) -> tuple[float, float, float]:
    """``(median, min, max)`` of finite-or-infinite values, NaNs dropped; all NaN if empty.

    ``+inf`` (a seed that never reached a threshold) takes part: it is larger than every step.

    >>> median_range([3.0, 1.0, math.inf])
    (3.0, 1.0, inf)
    """
    a = np.asarray([v for v in values if not (v is None or math.isnan(v))], dtype=float)
    if a.size == 0:
        return math.nan, math.nan, math.nan
    return float(np.median(a)), float(a.min()), float(a.max())


def mean_std(values: Iterable[float]) -> tuple[float, float]:
    """``(mean, population std)`` with NaNs dropped; NaN if empty."""
    a = np.asarray([v for v in values if not (v is None or math.isnan(v))], dtype=float)
    if a.size == 0:
        return math.nan, math.nan
    return float(a.mean()), float(a.std())


# ------------------------------------------------------------------------------ a sweep

def parse_run_name(name: str) -> tuple[str, str, int | None]:
    """``"{env}__{algo}__{seed}"`` -> ``(env, algo, seed)``; the algo label may hold ``__``.

    >>> parse_run_name("PointMaze-U__gsrl[NEIGH3]__2")
    ('PointMaze-U', 'gsrl[NEIGH3]', 2)
    """
    env, _, rest = name.partition("__")
    algo, _, seed = rest.rpartition("__")
    try:
        return env, algo, int(seed)
    except ValueError:
        return env, rest, None


def run_status(run_dir: Path) -> str:
    """``finished`` (``summary.json`` exists), ``failed`` (``error.txt``), ``unfinished``
    (the directory exists with neither) or ``missing``."""
    if (run_dir / "summary.json").is_file():
        return "finished"
    if (run_dir / "error.txt").is_file():
        return "failed"
    return "unfinished" if run_dir.is_dir() else "missing"


def first_line(text: str) -> str:
    """The first non-empty line of ``text`` (an error's one-line message)."""
    return next((line.strip() for line in text.splitlines() if line.strip()), "")


def collect_runs(sweep_dir: str | Path) -> pd.DataFrame:
    """One row per run directory in ``DIR/runs``: identity, status, error and metrics.

    Columns: ``run, env, algo, seed, status, error, total_timesteps, evaluations,
    steps_to_0.5, steps_to_0.9, final_success, best_success, asymptotic_success,
    seconds_per_env_step, wall_clock_seconds``. Thresholds a finished run never reached are
    ``inf``; success metrics of a finished run that logged no evaluation (``evaluations`` 0:
    a budget below ``eval_freq``) and every metric of a run that did not finish are NaN.

    :param sweep_dir: the sweep's output directory (``gsrl compare --out``)
    """
    rows: list[dict[str, Any]] = []
    root = Path(sweep_dir) / RUNS_SUBDIR
    for run_dir in sorted(p for p in root.glob("*") if p.is_dir()) if root.is_dir() else []:
        env, algo, seed = parse_run_name(run_dir.name)
        spec_file = run_dir / "spec.json"
        if spec_file.is_file():
            spec = json.loads(spec_file.read_text())
            env, algo, seed = spec.get("env", env), spec.get("algo", algo), spec.get("seed", seed)
        status = run_status(run_dir)
        row: dict[str, Any] = {"run": run_dir.name, "env": env, "algo": algo, "seed": seed,
                               "status": status, "error": ""}
        if status == "failed":
            row["error"] = first_line((run_dir / "error.txt").read_text())
        if status == "finished":
            summary = json.loads((run_dir / "summary.json").read_text())
            progress = run_dir / "progress.csv"
            rates = read_eval_curve(progress)[1] if progress.is_file() else np.zeros(0)
            row["total_timesteps"] = summary.get("total_timesteps", math.nan)
            evaluations = summary.get("evaluations")  # absent from older summaries
            row["evaluations"] = len(rates) if evaluations is None else int(evaluations)
            never = math.inf if row["evaluations"] else math.nan  # not reached / not measured
            for thr in THRESHOLDS:
                value = summary.get(f"steps_to_{thr:g}")
                row[f"steps_to_{thr:g}"] = never if value is None else float(value)
            for key in ("final_success", "best_success", "seconds_per_env_step",
                        "wall_clock_seconds"):
                value = summary.get(key)
                row[key] = math.nan if value is None else float(value)
            row["asymptotic_success"] = asymptotic_success(rates)
        rows.append(row)
        if status == "finished" and (run_dir / "progress.csv").is_file():
            alone = _policy_alone_row(row, run_dir / "progress.csv")
            if alone is not None:
                rows.append(alone)
    columns = ["run", "env", "algo", "seed", "status", "error", "total_timesteps", "evaluations",
               *[f"steps_to_{t:g}" for t in THRESHOLDS], "final_success", "best_success",
               "asymptotic_success", "seconds_per_env_step", "wall_clock_seconds"]
    return pd.DataFrame(rows, columns=columns)


def _policy_alone_row(row: dict[str, Any], progress: Path) -> dict[str, Any] | None:
    """The same run judged by its policy-alone evaluation (``eval_policy/success_rate``), as
    algo ``"{algo} (policy alone)"``; ``None`` when the run did not plan at test time."""
    steps, rates = read_eval_curve(progress, POLICY_EVAL_KEY)
    if not len(rates):
        return None
    curve = curve_summary(steps, rates, THRESHOLDS)
    out = {**row, "algo": f"{row['algo']}{POLICY_SUFFIX}", "evaluations": len(rates),
           "final_success": curve["final_success"], "best_success": curve["best_success"],
           "asymptotic_success": asymptotic_success(rates)}
    for thr in THRESHOLDS:   # never reached: later than the budget, as in collect_runs
        hit = curve[f"steps_to_{thr:g}"]
        out[f"steps_to_{thr:g}"] = math.inf if hit is None else float(hit)
    return out


def _ordered_groups(runs: pd.DataFrame, envs: Sequence[str] = (), algos: Sequence[str] = ()
                    ) -> list[tuple[str, str]]:
    """(env, algo) pairs present in ``runs``: the given orders first, then alphabetical; a
    policy-alone row right after its run's own."""
    present = {(str(e), str(a)) for e, a in zip(runs["env"], runs["algo"], strict=True)}

    def rank(seq: Sequence[str], x: str) -> tuple[int, str, bool]:
        alone = x.endswith(POLICY_SUFFIX)
        base = x[:-len(POLICY_SUFFIX)] if alone else x
        return (list(seq).index(base), "", alone) if base in seq else (len(seq), base, alone)

    return sorted(present, key=lambda p: (rank(envs, p[0]), rank(algos, p[1])))


def aggregate_runs(runs: pd.DataFrame, envs: Sequence[str] = (), algos: Sequence[str] = ()
                   ) -> pd.DataFrame:
    """The per-(env, algo) table of a sweep (see the module docstring for the statistics).

    :param runs: :func:`collect_runs` output
    :param envs: preferred env order (e.g. the sweep's ``--envs``)
    :param algos: preferred algo order
    :return: one row per (env, algo) with ``seeds, finished, failed, evaluated`` (finished
        seeds with at least one evaluation), and per metric
        ``<m>_median, <m>_min, <m>_max`` (steps to thresholds also ``<m>_reached``),
        ``asymptotic_success_mean/_std``
    """
    rows: list[dict[str, Any]] = []
    for env, algo in _ordered_groups(runs, envs, algos):
        group = runs[(runs["env"] == env) & (runs["algo"] == algo)]
        done = group[group["status"] == "finished"]
        row: dict[str, Any] = {"env": env, "algo": algo, "seeds": len(group),
                               "finished": len(done),
                               "failed": int((group["status"] == "failed").sum()),
                               "evaluated": int((done["evaluations"] > 0).sum()),
                               "budget_steps": (float(done["total_timesteps"].max())
                                                if len(done) else math.nan)}
        for thr in THRESHOLDS:
            key = f"steps_to_{thr:g}"
            values = done[key].to_numpy(float)
            row[f"{key}_median"], row[f"{key}_min"], row[f"{key}_max"] = median_range(values)
            row[f"{key}_reached"] = int(np.isfinite(values).sum())
        for key in ("final_success", "best_success", "seconds_per_env_step"):
            med, lo, hi = median_range(done[key].to_numpy(float))
            row[f"{key}_median"], row[f"{key}_min"], row[f"{key}_max"] = med, lo, hi
        row["asymptotic_success_mean"], row["asymptotic_success_std"] = mean_std(
            done["asymptotic_success"].to_numpy(float))
        rows.append(row)
    return pd.DataFrame(rows)


# ------------------------------------------------------------------------------ exploration

def exploration_counts(run_dir: str | Path, episodes: Sequence[int]
                       ) -> dict[int, tuple[float, float, str]]:
    """Graph size after each of ``episodes`` training episodes: ``{n: (nodes, edges, source)}``.

    Exact from the run's map snapshot ``maps/episode_{n:05d}.npz`` when it exists
    (source ``"map"``), else linearly interpolated between the ``progress.csv`` rows around
    episode ``n`` (source ``"log"``); episodes beyond the log are left out.

    :param run_dir: a run directory
    :param episodes: episode counts, e.g. ``(10, 50, 100)`` (App. F.5)
    """
    path = Path(run_dir)
    out: dict[int, tuple[float, float, str]] = {}
    ep, nodes, edges = (read_exploration_curve(path / "progress.csv")
                        if (path / "progress.csv").is_file() else (np.zeros(0),) * 3)
    for n in episodes:
        snap = path / "maps" / f"episode_{n:05d}.npz"
        if snap.is_file():
            with np.load(snap, allow_pickle=False) as data:
                out[n] = (float(len(data["nodes"])), float(len(data["edges"])), "map")
        elif ep.size and ep[0] <= n <= ep[-1]:
            out[n] = (float(np.interp(n, ep, nodes)), float(np.interp(n, ep, edges)), "log")
    return out


def exploration_table(sweep_dir: str | Path, runs: pd.DataFrame,
                      episodes: Sequence[int] = (10, 50, 100), envs: Sequence[str] = (),
                      algos: Sequence[str] = ()) -> pd.DataFrame:
    """App. F.5's comparison: graph nodes and edges after ``episodes`` episodes, per (env,
    algo): mean and std over the finished seeds that got that far, and how many did.

    :param sweep_dir: the sweep directory
    :param runs: :func:`collect_runs` output
    """
    root = Path(sweep_dir) / RUNS_SUBDIR
    rows: list[dict[str, Any]] = []
    for env, algo in _ordered_groups(runs, envs, algos):
        if algo.endswith(POLICY_SUFFIX):   # the same runs as the planning rows
            continue
        group = runs[(runs["env"] == env) & (runs["algo"] == algo)
                     & (runs["status"] == "finished")]
        counts = [exploration_counts(root / str(name), episodes) for name in group["run"]]
        for n in episodes:
            got = [c[n] for c in counts if n in c]
            if not got:
                continue
            nodes_mean, nodes_std = mean_std(g[0] for g in got)
            edges_mean, edges_std = mean_std(g[1] for g in got)
            rows.append({"env": env, "algo": algo, "episode": n, "seeds": len(got),
                         "nodes_mean": nodes_mean, "nodes_std": nodes_std,
                         "edges_mean": edges_mean, "edges_std": edges_std,
                         "source": "+".join(sorted({g[2] for g in got}))})
    return pd.DataFrame(rows, columns=["env", "algo", "episode", "seeds", "nodes_mean",
                                       "nodes_std", "edges_mean", "edges_std", "source"])


# ------------------------------------------------------------------------------ writing

def _steps(x: float) -> str:
    if math.isnan(x):
        return "n/a"
    if math.isinf(x):
        return "never"
    return f"{x / 1000:.3g}k" if x >= 1000 else f"{x:.0f}"


def _rate(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{x:.2f}"


def _ms(x: float) -> str:
    return "n/a" if math.isnan(x) else f"{1000 * x:.2f}"


def _cell(row: pd.Series, key: str, fmt: Any) -> str:
    med, lo, hi = row[f"{key}_median"], row[f"{key}_min"], row[f"{key}_max"]
    if math.isnan(med):
        return "n/a"
    return f"{fmt(med)} [{fmt(lo)}–{fmt(hi)}]"


def summary_markdown(table: pd.DataFrame, runs: pd.DataFrame,
                     exploration: pd.DataFrame | None = None, title: str = "") -> str:
    """The human-readable ``summary.md``: the per-(env, algo) table, the exploration table
    and the list of failed or unfinished runs.

    :param table: :func:`aggregate_runs` output
    :param runs: :func:`collect_runs` output
    :param exploration: :func:`exploration_table` output (optional)
    :param title: first heading
    """
    out = [f"# {title or 'Sweep summary'}", ""]
    out.append("Median [min–max] over finished seeds; steps to a threshold count a seed that "
               "never reached it as later than the budget (`never`), and `n/k` is how many "
               "of the k evaluated seeds reached it. Asymptote = mean of each seed's last "
               f"{ASYMPTOTE_EVALS} evaluations, mean ± std over seeds. Wall-clock in ms per "
               "env step (training and evaluation, as run).")
    out.append("")
    header = ["env", "algo", "seeds", *[f"steps to {t:g}" for t in THRESHOLDS],
              "final success", "best success", "asymptote", "ms / env step"]
    out.append("| " + " | ".join(header) + " |")
    out.append("|" + "---|" * len(header))
    for _, row in table.iterrows():
        seeds = f"{row['finished']}/{row['seeds']}"
        if row["failed"]:
            seeds += f" ({row['failed']} failed)"
        unevaluated = row["finished"] - row["evaluated"]
        if unevaluated:
            seeds += f" ({unevaluated} without evaluation)"
        cells = [str(row["env"]), f"`{row['algo']}`", seeds]
        for thr in THRESHOLDS:
            key = f"steps_to_{thr:g}"
            cell = _cell(row, key, _steps)
            if row["evaluated"]:
                cell += f" {row[f'{key}_reached']}/{row['evaluated']}"
            cells.append(cell)
        cells += [_cell(row, "final_success", _rate), _cell(row, "best_success", _rate)]
        mean, std = row["asymptotic_success_mean"], row["asymptotic_success_std"]
        cells.append("n/a" if math.isnan(mean) else f"{mean:.2f} ± {std:.2f}")
        cells.append(_cell(row, "seconds_per_env_step", _ms))
        out.append("| " + " | ".join(cells) + " |")
    if len(table) and (table["finished"] > table["evaluated"]).any():
        out += ["", "A run *without evaluation* logged none (its budget was below `eval_freq`): "
                    "its success columns are `n/a`, and it is left out of them."]
    if exploration is not None and len(exploration):
        out += ["", "## Exploration (App. F.5)", "",
                "Graph nodes and edges after n training episodes, mean ± std over seeds "
                "(`map`: exact, from the run's map snapshot; `log`: interpolated from "
                "progress.csv).", "",
                "| env | algo | episode | seeds | nodes | edges | source |",
                "|---|---|---|---|---|---|---|"]
        for _, row in exploration.iterrows():
            out.append(f"| {row['env']} | `{row['algo']}` | {row['episode']} | {row['seeds']} "
                       f"| {row['nodes_mean']:.1f} ± {row['nodes_std']:.1f} "
                       f"| {row['edges_mean']:.1f} ± {row['edges_std']:.1f} | {row['source']} |")
    bad = runs[runs["status"] != "finished"]
    if len(bad):
        out += ["", "## Runs that did not finish", ""]
        for _, row in bad.iterrows():
            reason = row["error"] or "(interrupted: re-run the same command to resume)"
            out.append(f"- `{row['run']}`: {row['status']}: {reason}")
    return "\n".join(out) + "\n"


def read_sweep_plan(sweep_dir: str | Path) -> dict[str, Any]:
    """The sweep's ``sweep.json`` (envs, algos, seeds, ... as planned), ``{}`` if absent."""
    path = Path(sweep_dir) / "sweep.json"
    return json.loads(path.read_text()) if path.is_file() else {}


def write_sweep_summary(sweep_dir: str | Path, title: str = "",
                        exploration_episodes: Sequence[int] = (10, 50, 100)
                        ) -> tuple[Path, Path]:
    """Write ``DIR/summary.csv`` (machine-readable, one row per (env, algo); ``inf`` =
    threshold not reached), ``DIR/runs.csv`` (one row per run) and ``DIR/summary.md``.

    :param sweep_dir: the sweep's output directory
    :param title: heading of ``summary.md`` (default: the sweep's name if planned)
    :param exploration_episodes: episodes of the exploration table
    :return: the csv and md paths
    """
    root = Path(sweep_dir)
    plan = read_sweep_plan(root)
    envs, algos = plan.get("envs", []), plan.get("algos", [])
    runs = collect_runs(root)
    table = aggregate_runs(runs, envs, algos)
    exploration = exploration_table(root, runs, exploration_episodes, envs, algos)
    csv_path, md_path = root / "summary.csv", root / "summary.md"
    table.to_csv(csv_path, index=False)
    runs.to_csv(root / "runs.csv", index=False)
    if len(exploration):
        exploration.to_csv(root / "exploration.csv", index=False)
    md_path.write_text(summary_markdown(table, runs, exploration,
                                        title=title or plan.get("title", "")))
    return csv_path, md_path
