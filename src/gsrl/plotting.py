"""Pictures drawn from logged files only (never from agent code).

- :func:`plot_learning_curve`: one run's evaluation success vs env steps (``learning_curve.png``);
- :func:`plot_learning_curves`: a sweep's curves like the paper's Fig. 6: mean over seeds with a
  shaded ±1 std band, a dashed line at each algorithm's asymptotic success, one panel per env;
- :func:`plot_exploration`: graph nodes and edges vs training episodes (App. F.5), mean ± std;
- :func:`plot_map` / :func:`plot_map_row`: the map like Fig. 8, from the ``maps/*.npz`` snapshots
  (:mod:`gsrl.sb3.map_callback` documents their arrays): maze walls, nodes coloured by
  certainty, boundary groups as coloured outlines, ``s_last``, the chosen goal, start, target;
- :func:`plot_sweep`: all of the above for a sweep directory (``gsrl plot DIR``).

Inputs are ``progress.csv``, ``summary.json``, ``sweep.json`` and the map ``.npz`` files; the maze
walls come from the env's registered layout (data in :mod:`gsrl.envs.layouts`). This module
imports neither SB3, torch nor any agent code.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.collections import LineCollection
from matplotlib.patches import Rectangle
from matplotlib.ticker import FuncFormatter
from mpl_toolkits.axes_grid1 import make_axes_locatable

from gsrl.summary import (
    ASYMPTOTE_EVALS,
    EVAL_KEY,
    POLICY_EVAL_KEY,
    POLICY_SUFFIX,
    RUNS_SUBDIR,
    collect_runs,
    read_eval_curve,
    read_exploration_curve,
    read_sweep_plan,
)

GROUP_COLOURS = ("#d62728", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf")
"""Outline colour of boundary group ``C_1, C_2, ...`` on the map."""


def plot_learning_curve(progress_csv: str | Path, out_png: str | Path, title: str = "") -> Path:
    """Evaluation success rate against env steps for one run.

    :param progress_csv: the run's ``progress.csv``
    :param out_png: where to write the PNG
    :param title: figure title (e.g. ``PointMaze-U / her / seed 0``)
    :return: the PNG path
    """
    steps, rates = read_eval_curve(progress_csv)
    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    if len(steps):
        ax.plot(steps, rates, marker="o", ms=3, lw=1.5, color="tab:blue")
        ax.axhline(rates.max(), ls="--", lw=1, color="tab:blue", alpha=0.6,
                   label=f"best {rates.max():.2f}")
        ax.legend(loc="lower right")
    else:
        _no_data(ax, "no evaluation logged yet")
    ax.set_xlabel("env steps")
    ax.set_ylabel("evaluation success rate")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    out = Path(out_png)
    fig.savefig(out)
    plt.close(fig)
    return out


# ------------------------------------------------------------------------------ helpers

def _no_data(ax: Axes, text: str) -> None:
    ax.text(0.5, 0.5, text, ha="center", va="center", transform=ax.transAxes, color="0.4")


def algo_colours(algos: Sequence[str]) -> dict[str, Any]:
    """A fixed colour per algorithm label (tab10 in the given order), shared by all plots."""
    cmap = plt.get_cmap("tab10")
    return {a: cmap(i % 10) for i, a in enumerate(algos)}


def mean_std_on_grid(curves: Sequence[tuple[np.ndarray, np.ndarray]]
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Average curves logged at (possibly) different x: on the union of their x values,
    each curve linearly interpolated inside its own x range (NaN outside).

    :param curves: ``(x, y)`` per seed, ``x`` sorted
    :return: ``(grid, mean, std, count)``; ``std`` is the population std over the curves that
        cover each grid point, ``count`` how many do
    """
    curves = [(np.asarray(x, float), np.asarray(y, float)) for x, y in curves if len(x)]
    if not curves:
        empty = np.zeros(0)
        return empty, empty, empty, empty
    grid = np.unique(np.concatenate([x for x, _ in curves]))
    stack = np.full((len(curves), grid.size), np.nan)
    for i, (x, y) in enumerate(curves):
        inside = (grid >= x[0]) & (grid <= x[-1])
        stack[i, inside] = np.interp(grid[inside], x, y)
    count = np.sum(~np.isnan(stack), axis=0)
    mean = np.nanmean(stack, axis=0)
    std = np.nanstd(stack, axis=0)
    return grid, mean, std, count


def _panel_grid(n: int, ncols_max: int = 3, size: tuple[float, float] = (5.2, 3.8)
                ) -> tuple[Any, list[Axes]]:
    ncols = max(1, min(n, ncols_max))
    nrows = max(1, math.ceil(n / ncols))
    fig, axes = plt.subplots(nrows, ncols, figsize=(size[0] * ncols, size[1] * nrows),
                             dpi=100, squeeze=False)
    flat = list(axes.ravel())
    for ax in flat[n:]:
        ax.set_visible(False)
    return fig, flat[:n]


def _sweep_runs(sweep_dir: Path) -> tuple[Any, list[str], list[str]]:
    """Finished runs of a sweep and the env / algo orders (planned first, then the rest)."""
    plan = read_sweep_plan(sweep_dir)
    runs = collect_runs(sweep_dir)
    done = runs[runs["status"] == "finished"]
    envs = [e for e in plan.get("envs", []) if e in set(runs["env"])]
    envs += sorted(set(runs["env"]) - set(envs))
    algos = [a for a in plan.get("algos", []) if a in set(runs["algo"])]
    algos += sorted(set(runs["algo"]) - set(algos))
    return done, envs, algos


# ------------------------------------------------------------------------------ Fig. 6

_METHOD_TAG = re.compile(r"^(?P<name>gsrl)\[(?P<method>paper|default)\+(?P<rest>[^\]]+)\]$")


def _base_label(algo: str) -> str:
    """The run label of a sweep-table label: ``gsrl (policy alone)`` -> ``gsrl``."""
    return algo[:-len(POLICY_SUFFIX)] if algo.endswith(POLICY_SUFFIX) else algo


def curve_panel(label: str) -> tuple[str, str]:
    """Which panel of a sweep that runs settings on two methods draws ``label``, and the
    setting it stands for (which keeps its colour in every panel).

    ``gsrl[paper+X]`` is setting ``gsrl[X]`` on the paper's algorithm (``gsrl[default+X]``:
    on the default); the policy-alone evaluation of a planning label is the label on its own
    panel. Any other ``+`` in a tag is part of the label's own name.

    >>> curve_panel("gsrl[paper+NEIGH3]"), curve_panel("gsrl[NEIGH3] (policy alone)")
    (('paper', 'gsrl[NEIGH3]'), ('policy alone', 'gsrl[NEIGH3]'))
    >>> curve_panel("her"), curve_panel("her[norm+clip]"), curve_panel("gsrl[default+ALL]")
    (('', 'her'), ('', 'her[norm+clip]'), ('', 'gsrl[ALL]'))
    """
    alone = label.endswith(POLICY_SUFFIX)
    base = _base_label(label)
    match = _METHOD_TAG.match(base)
    if match is not None and match.group("method") == "default":
        return ("policy alone" if alone else ""), f"gsrl[{match.group('rest')}]"
    if match is not None:
        base = f"{match.group('name')}[{match.group('rest')}]"
        return (match.group("method") + (" policy alone" if alone else "")), base
    return ("policy alone" if alone else ""), base


def _steps_label(x: float, _pos: Any = None) -> str:
    """Tick label of an env-step axis: ``2500`` -> ``2.5k``, ``1e6`` -> ``1M``."""
    if abs(x) >= 1e6:
        return f"{x / 1e6:g}M"
    return f"{x / 1e3:g}k" if abs(x) >= 1e3 else f"{x:g}"


_PANEL_TITLES = {"": "the default GSRL", "policy alone": "the default GSRL, its policy alone",
                 "paper": "the paper's GSRL"}


def evaluation_panels(algos: Sequence[str]) -> list[tuple[str, list[str]]]:
    """The two panels of a sweep where some methods plan at test time (GSRL's waypoints,
    MAP's landmarks) and others do not: each method as it is evaluated, then every policy
    alone (a method that does not plan is its policy alone, so it is drawn in both). A sweep
    without policy-alone rows gets one panel.

    >>> for title, members in evaluation_panels(["gsrl", "her", "gsrl (policy alone)"]):
    ...     print(f"{title}: {members}")
    as each method is evaluated: ['gsrl', 'her']
    the policies alone: ['gsrl (policy alone)', 'her']
    >>> evaluation_panels(["her", "cher"])
    [('', ['her', 'cher'])]
    """
    alone = {_base_label(a) for a in algos if a.endswith(POLICY_SUFFIX)}
    evaluated = [a for a in algos if not a.endswith(POLICY_SUFFIX)]
    if not alone:
        return [("", evaluated)]
    policies = [a + POLICY_SUFFIX if a in alone else a for a in evaluated]
    return [("as each method is evaluated", evaluated), ("the policies alone", policies)]



LEGEND_LINE_CHARS = 44
"""Characters of legend text that fit across one learning-curve panel at font size 8."""


def legend_columns(labels: list[str], most: int) -> int:
    """Legend columns under a panel: ``most``, or fewer so that no row of labels is wider than
    the panel (:data:`LEGEND_LINE_CHARS`; long labels would run into the next panel's legend).

    >>> legend_columns(["her (n=5, asym. 1.00)", "gsrl (n=5, asym. 1.00)"], 2)
    2
    >>> legend_columns(["gsrl[norm+clip+unmapped50] (n=5, asym. 0.93)", "her (n=5)"], 2)
    1
    """
    longest = max((len(label) for label in labels), default=0)
    return max(1, min(most, LEGEND_LINE_CHARS // max(longest, 1)))


def plot_learning_curves(sweep_dir: str | Path, out_png: str | Path | None = None) -> Path:
    """Fig. 6 style: evaluation success vs env steps per env panel; per algorithm the mean
    over seeds (solid), ±1 std (shaded, clipped to [0, 1]) and the asymptotic success
    (dashed: mean over seeds of each seed's last evaluations). Finished runs that logged no
    evaluation (a budget below ``eval_freq``) are left out of the curves and named in the
    panel's top-left corner.

    A sweep that runs its settings on two methods (``gsrl[X]`` and ``gsrl[paper+X]``, the
    paper's ablation presets) gets a panel per env and method, the policy-alone evaluation of
    planning runs a panel of its own, and each setting the same colour in every panel
    (:func:`curve_panel`), so a panel reads like the paper's. A sweep of methods where some
    plan at test time gets two panels per env, each method as evaluated and every policy
    alone, a method in the same colour in both (:func:`evaluation_panels`).

    :param sweep_dir: a sweep directory (``DIR/runs/*/progress.csv``)
    :param out_png: default ``DIR/plots/learning_curves.png``
    :return: the PNG path
    """
    root = Path(sweep_dir)
    out = Path(out_png) if out_png is not None else root / "plots" / "learning_curves.png"
    done, envs, algos = _sweep_runs(root)
    split = any(curve_panel(a)[0] not in ("", "policy alone") for a in algos)
    if split:   # the default's panel, its policy alone, then the other methods'
        groups = sorted(dict.fromkeys(curve_panel(a)[0] for a in algos),
                        key=lambda g: (g not in ("", "policy alone"), g != ""))
        settings = list(dict.fromkeys(curve_panel(a)[1] for a in algos))
        by_setting = algo_colours(settings)
        colours = {a: by_setting[curve_panel(a)[1]] for a in algos}
        algos = sorted(algos, key=lambda a: settings.index(curve_panel(a)[1]))
        titled = [(_PANEL_TITLES.get(g, g), [a for a in algos if curve_panel(a)[0] == g])
                  for g in groups]
    else:   # one method per colour in both panels
        titled = evaluation_panels(algos)
        by_method = algo_colours(titled[0][1])
        colours = {a: by_method[_base_label(a)] for a in algos}
    panels = [(env, title, members) for env in envs for title, members in titled]
    fig, axes = _panel_grid(max(len(panels), 1), ncols_max=3 if split else len(titled),
                            size=(5.2, 3.8) if split else (6.0, 4.4))
    if not envs:
        _no_data(axes[0], "no finished runs")
    for ax, (env, title, members) in zip(axes, panels, strict=False):
        drawn = False
        unevaluated: list[str] = []
        for algo in members:
            runs = done[(done["env"] == env) & (done["algo"] == algo)]
            key = POLICY_EVAL_KEY if algo.endswith(POLICY_SUFFIX) else EVAL_KEY
            curves = [read_eval_curve(path, key) for path in (
                root / RUNS_SUBDIR / str(r) / "progress.csv" for r in runs["run"])
                if path.is_file()]
            curves = [c for c in curves if len(c[0])]
            if len(curves) < len(runs):
                unevaluated.append(f"{algo} ({len(runs) - len(curves)} of {len(runs)})")
            if not curves:
                continue
            grid, mean, std, _ = mean_std_on_grid(curves)
            colour = colours[algo]
            asym = float(np.mean([y[-ASYMPTOTE_EVALS:].mean() for _, y in curves]))
            ax.plot(grid, mean, color=colour, lw=1.8,
                    label=f"{algo} (n={len(curves)}, asym. {asym:.2f})")
            ax.fill_between(grid, np.clip(mean - std, 0, 1), np.clip(mean + std, 0, 1),
                            color=colour, alpha=0.18, lw=0)
            ax.axhline(asym, color=colour, ls="--", lw=1.1, alpha=0.9)
            drawn = True
        if not drawn:
            _no_data(ax, "no evaluations logged")
        else:
            labels = ax.get_legend_handles_labels()[1]
            ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.25),
                      ncol=legend_columns(labels, 1 if split else 2), fontsize=8, frameon=False)
        if unevaluated:
            ax.text(0.02, 0.97, "runs without evaluation, not drawn:\n" + "\n".join(unevaluated),
                    ha="left", va="top", transform=ax.transAxes, fontsize=7.5, color="0.35")
        ax.set_title(f"{env}: {title}" if title else env, fontsize=10)
        ax.set_xlabel("env steps")
        ax.xaxis.set_major_formatter(FuncFormatter(_steps_label))
        ax.set_ylabel("evaluation success rate")
        ax.set_ylim(-0.03, 1.03)
        ax.grid(alpha=0.3)
    fig.suptitle("evaluation success: mean ± std over seeds\ndashed: asymptote (mean of the "
                 f"last {ASYMPTOTE_EVALS} evaluations)", fontsize=9)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


# ------------------------------------------------------------------------------ App. F.5

def plot_exploration(sweep_dir: str | Path, out_png: str | Path | None = None) -> Path:
    """App. F.5 style: graph nodes and edges (the map's states and transitions) vs training
    episodes, per algorithm mean ± std over seeds; one row per env. HER runs show their
    passive graph (same discretiser, fed by the same transitions).

    :param sweep_dir: a sweep directory
    :param out_png: default ``DIR/plots/exploration.png``
    :return: the PNG path
    """
    root = Path(sweep_dir)
    out = Path(out_png) if out_png is not None else root / "plots" / "exploration.png"
    done, envs, algos = _sweep_runs(root)
    colours = algo_colours(algos)
    rows = max(len(envs), 1)
    fig, axes = plt.subplots(rows, 2, figsize=(10.5, 3.6 * rows), dpi=100, squeeze=False)
    if not envs:
        _no_data(axes[0, 0], "no finished runs")
    for r, env in enumerate(envs):
        ax_nodes, ax_edges = axes[r]
        drawn = False
        for algo in algos:
            if algo.endswith(POLICY_SUFFIX):   # the same runs as their planning label
                continue
            runs = done[(done["env"] == env) & (done["algo"] == algo)]
            logs = [read_exploration_curve(root / RUNS_SUBDIR / str(run) / "progress.csv")
                    for run in runs["run"]]
            logs = [log for log in logs if len(log[0])]
            if not logs:
                continue
            for ax, idx in ((ax_nodes, 1), (ax_edges, 2)):
                grid, mean, std, _ = mean_std_on_grid([(lg[0], lg[idx]) for lg in logs])
                ax.plot(grid, mean, color=colours[algo], lw=1.6, label=f"{algo} (n={len(logs)})")
                ax.fill_between(grid, mean - std, mean + std, color=colours[algo], alpha=0.18,
                                lw=0)
            drawn = True
        for ax, what in ((ax_nodes, "nodes (visited cells)"), (ax_edges, "edges (transitions)")):
            ax.set_title(f"{env}: graph {what}", fontsize=10)
            ax.set_xlabel("training episodes")
            ax.set_ylabel(what.split()[0])
            ax.grid(alpha=0.3)
            if drawn:
                ax.legend(loc="lower right", fontsize=8, framealpha=0.85)
            else:
                _no_data(ax, "no graph logged")
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out)
    plt.close(fig)
    return out


# ------------------------------------------------------------------------------ Fig. 8

def maze_geometry(env_id: str) -> tuple[list[tuple[float, float, float, float]],
                                         tuple[float, float, float, float]] | None:
    """Wall rectangles and the outer box of a built-in maze, **in goal coordinates**.

    The layout is found from the env's registration kwargs (``gymnasium.spec(id).kwargs
    ["layout"]``), or a custom maze's preset (:func:`register_run_maze`). World ``(0, 0)``
    sits at the preset's ``goal_low`` (0 for the point mazes; -0.5 for the grid mazes, whose
    cell ``(x, y)`` is the unit square around goal ``(x, y)``).

    :param env_id: e.g. ``"PointMaze-U"``
    :return: ``(walls [(x0, y0, x1, y1)], box (x0, y0, x1, y1))``, or ``None`` for an env
        without a known 2-D layout
    """
    import gymnasium

    import gsrl.envs  # noqa: F401  (registers the ids)
    from gsrl.envs.layouts import get_layout
    from gsrl.envs.presets import get_preset

    try:
        preset = get_preset(env_id)
        # a custom maze's preset holds its layout; a built-in id's registration names it
        name = preset.kwargs.get("layout") or gymnasium.spec(env_id).kwargs.get("layout")
        layout = get_layout(name) if name is not None else None
        origin = np.asarray(preset.goal_low, dtype=float)
    except (gymnasium.error.Error, KeyError, ValueError, TypeError):
        return None
    if layout is None or origin.size != 2:
        return None
    ox, oy = float(origin[0]), float(origin[1])
    walls = [(x0 + ox, y0 + oy, x1 + ox, y1 + oy) for x0, y0, x1, y1 in layout.wall_rectangles()]
    return walls, (ox, oy, layout.width + ox, layout.height + oy)


def load_map(npz_path: str | Path) -> dict[str, np.ndarray]:
    """The arrays of a map snapshot (plain arrays; no pickles)."""
    with np.load(npz_path, allow_pickle=False) as data:
        return {k: data[k] for k in data.files}


def draw_map(ax: Axes, snap: dict[str, np.ndarray], title: str | None = None,
             colourbar: bool = True) -> None:
    """Draw one map snapshot on ``ax`` (Fig. 8 style).

    Walls grey; the discretiser's cells as a faint grid; edges as thin lines between the
    nodes' representative achieved goals; nodes coloured by certainty (0 .. ``|A|``); boundary
    nodes outlined, in their group's colour when the snapshot has groups (thick outline: the
    selected group), else red; ``s_last`` a red cross, the start a green square, the real target
    a gold star, the chosen behaviour goal a magenta diamond (when it is not the target), the
    previous behaviour goals (up to 20, ``recent_goals``) small magenta dots, darker = newer.

    :param ax: the axes
    :param snap: :func:`load_map` output
    :param title: default: env, proposer, episode and graph sizes
    :param colourbar: add a certainty colour bar
    """
    env_id = str(snap["env_id"])
    nodes, pos = snap["nodes"], snap["node_ag"]
    low, high, bins = snap["disc_low"], snap["disc_high"], snap["disc_bins"]
    if pos.ndim != 2 or pos.shape[1] < 2:
        _no_data(ax, "map snapshots need a goal space of >= 2 dimensions")
        return
    xy = pos[:, :2]
    index = {int(c): i for i, c in enumerate(nodes)}

    geometry = maze_geometry(env_id)
    for k in range(int(bins[0]) + 1):
        ax.axvline(low[0] + k * (high[0] - low[0]) / bins[0], color="0.9", lw=0.5, zorder=0)
    for k in range(int(bins[1]) + 1):
        ax.axhline(low[1] + k * (high[1] - low[1]) / bins[1], color="0.9", lw=0.5, zorder=0)
    if geometry is not None:
        walls, box = geometry
        for x0, y0, x1, y1 in walls:
            ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, facecolor="0.55",
                                   edgecolor="0.35", zorder=1))
        ax.add_patch(Rectangle((box[0], box[1]), box[2] - box[0], box[3] - box[1], fill=False,
                               edgecolor="0.2", lw=2, zorder=1))
        ax.set_xlim(box[0] - 0.3, box[2] + 0.3)
        ax.set_ylim(box[1] - 0.3, box[3] + 0.3)
    else:
        ax.set_xlim(low[0], high[0])
        ax.set_ylim(low[1], high[1])

    edges = snap["edges"]
    segments = [(xy[index[int(u)]], xy[index[int(v)]]) for u, v in edges
                if u != v and int(u) in index and int(v) in index]
    if segments:
        ax.add_collection(LineCollection(segments, colors="0.45", linewidths=0.4, alpha=0.35,
                                         zorder=2))
    size_a = max(int(snap["action_size"]), 1)
    points = ax.scatter(xy[:, 0], xy[:, 1], c=snap["certainty"], cmap="viridis", vmin=0,
                        vmax=size_a, s=22, zorder=3, edgecolors="none")
    if colourbar:  # a colour-bar axis as tall as the (equal-aspect) map
        ax.set_aspect("equal")
        cax = make_axes_locatable(ax).append_axes("right", size="4%", pad=0.08)
        bar = ax.figure.colorbar(points, cax=cax)
        bar.set_label(f"certainty (|A| = {size_a})")

    s_last = int(snap["s_last"])
    member, selected = snap["group_member"], int(snap["selected_group"])
    boundary = snap["boundary"].astype(bool)
    if member.shape[0]:
        for k in range(member.shape[0]):
            mask = member[k] & (nodes != s_last)
            chosen = k == selected
            ax.scatter(xy[mask, 0], xy[mask, 1], s=70 if chosen else 48, facecolors="none",
                       edgecolors=GROUP_COLOURS[k % len(GROUP_COLOURS)],
                       linewidths=2.2 if chosen else 1.0, zorder=4,
                       label=f"group C{k + 1}{' (selected)' if chosen else ''}: "
                             f"{int(mask.sum())}")
    else:
        ax.scatter(xy[boundary, 0], xy[boundary, 1], s=48, facecolors="none",
                   edgecolors=GROUP_COLOURS[0], linewidths=1.0, zorder=4,
                   label=f"boundary: {int(boundary.sum())}")

    def mark(cell: int, **kw: Any) -> None:
        if cell in index and np.all(np.isfinite(xy[index[cell]])):
            x, y = xy[index[cell]]
            ax.scatter([x], [y], edgecolors="black", linewidths=0.8, **{"zorder": 6, **kw})

    mark(int(snap["start"]), marker="s", s=90, color="tab:green", label="start")
    mark(s_last, marker="X", s=130, color="red", label="s_last", zorder=8)
    target, goal = snap["target_goal"][:2], snap["behaviour_goal"][:2]
    recent = np.asarray(snap.get("recent_goals", np.zeros((0, 2))), dtype=np.float64)
    if recent.ndim == 2 and recent.shape[0] > 1 and recent.shape[1] >= 2:
        past = recent[:-1, :2]   # the last one is the chosen goal itself
        shade = np.linspace(0.25, 1.0, len(past))
        ax.scatter(past[:, 0], past[:, 1], marker="o", s=26, c=shade, cmap="RdPu", vmin=0,
                   vmax=1, edgecolors="black", linewidths=0.4, zorder=6,
                   label=f"previous goals: {len(past)}")
    if np.all(np.isfinite(target)):
        ax.scatter([target[0]], [target[1]], marker="*", s=260, color="gold",
                   edgecolors="black", lw=0.8, zorder=6, label="real target")
    if np.all(np.isfinite(goal)) and not np.allclose(goal, target):
        ax.scatter([goal[0]], [goal[1]], marker="D", s=90, color="magenta",
                   edgecolors="black", lw=0.8, zorder=7, label="chosen goal")
    ax.set_aspect("equal")
    ax.set_xlabel("achieved goal x")
    ax.set_ylabel("achieved goal y")
    if title is None:
        title = (f"{env_id} / {snap['proposer']}: after episode {int(snap['episode'])}\n"
                 f"{nodes.size} nodes, {len(edges)} edges, {int(boundary.sum())} boundary")
    ax.set_title(title, fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=3, fontsize=7.5,
              frameon=False)


def _map_height(snap: dict[str, np.ndarray], width: float) -> float:
    """Figure height for a map panel of ``width`` inches: the goal box's aspect plus room for
    the title and the legend."""
    low, high = snap["disc_low"], snap["disc_high"]
    aspect = float((high[1] - low[1]) / (high[0] - low[0])) if low.size >= 2 else 1.0
    return 0.85 * width * min(max(aspect, 0.4), 2.5) + 1.8


def plot_map(npz_path: str | Path, out_png: str | Path | None = None) -> Path:
    """Draw one map snapshot to a PNG (default: beside the ``.npz``).

    :param npz_path: ``RUN_DIR/maps/episode_{n:05d}.npz``
    :param out_png: output path
    :return: the PNG path
    """
    src = Path(npz_path)
    out = Path(out_png) if out_png is not None else src.with_suffix(".png")
    snap = load_map(src)
    fig, ax = plt.subplots(figsize=(6.4, _map_height(snap, 6.4)), dpi=110)
    draw_map(ax, snap)
    fig.tight_layout()
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def plot_map_row(npz_paths: Sequence[str | Path], out_png: str | Path, title: str = "") -> Path:
    """Several snapshots of one run side by side (e.g. episodes 10, 50, 100 as in Fig. 8).

    :param npz_paths: snapshot files, drawn left to right
    :param out_png: output path
    :param title: figure title
    :return: the PNG path
    """
    n = max(len(npz_paths), 1)
    snaps = [load_map(path) for path in npz_paths]
    height = _map_height(snaps[0], 6.0) if snaps else 6.6
    fig, axes = plt.subplots(1, n, figsize=(6.0 * n, height), dpi=100, squeeze=False)
    for ax, snap in zip(axes[0], snaps, strict=False):
        draw_map(ax, snap, colourbar=True)
    if not npz_paths:
        _no_data(axes[0, 0], "no map snapshots")
    if title:
        fig.suptitle(title)
    fig.tight_layout()
    out = Path(out_png)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, bbox_inches="tight")
    plt.close(fig)
    return out


def register_run_maze(run_dir: str | Path) -> None:
    """Make a run's custom maze (``maze`` in its ``config.yaml``) known to
    :func:`maze_geometry` in this process, so its map shows the walls; a run without one, or
    an unreadable config, is left alone (the map is drawn without walls)."""
    import yaml

    from gsrl.envs.custom_maze import MazeError, load_maze
    from gsrl.envs.presets import register_custom_maze

    path = Path(run_dir) / "config.yaml"
    try:
        config = yaml.safe_load(path.read_text()) if path.is_file() else None
        if isinstance(config, dict) and config.get("maze") and config.get("env"):
            register_custom_maze(str(config["env"]), load_maze(str(config["maze"])))
    except (OSError, yaml.YAMLError, MazeError, ValueError):
        return


def plot_run_maps(run_dir: str | Path, episodes: Sequence[int] | None = None) -> list[Path]:
    """``gsrl map``: one PNG per saved snapshot of a run (``maps/episode_{n:05d}.png``).

    :param run_dir: a run directory with ``maps/*.npz``
    :param episodes: which snapshots (default: every one saved)
    :raises FileNotFoundError: a requested episode has no snapshot (the message lists the
        saved ones)
    """
    register_run_maze(run_dir)
    maps = Path(run_dir) / "maps"
    saved = sorted(maps.glob("episode_*.npz"))
    if episodes is None:
        chosen = saved
    else:
        chosen = [maps / f"episode_{n:05d}.npz" for n in episodes]
        missing = [p for p in chosen if not p.is_file()]
        if missing:
            have = ", ".join(str(int(p.stem.split("_")[1])) for p in saved) or "none"
            raise FileNotFoundError(f"no map snapshot for episode(s) "
                                    f"{', '.join(str(int(p.stem.split('_')[1])) for p in missing)}"
                                    f" in {str(maps)!r}; saved episodes: {have} (set "
                                    "map_episodes=... when training)")
    return [plot_map(p) for p in chosen]


# ------------------------------------------------------------------------------ a sweep

def plot_sweep(sweep_dir: str | Path) -> list[Path]:
    """Every sweep picture into ``DIR/plots``: ``learning_curves.png``, ``exploration.png`` and,
    for the first finished seed of each (env, algo) with map snapshots,
    ``maps/{env}__{algo}__{seed}.png`` (its snapshots side by side).

    :param sweep_dir: a sweep directory
    :return: the PNGs written
    """
    root = Path(sweep_dir)
    written = [plot_learning_curves(root), plot_exploration(root)]
    done, envs, algos = _sweep_runs(root)
    for env in envs:
        for algo in algos:
            runs = done[(done["env"] == env) & (done["algo"] == algo)].sort_values("seed")
            for run in runs["run"]:
                snaps = sorted((root / RUNS_SUBDIR / str(run) / "maps").glob("episode_*.npz"))
                if snaps:
                    register_run_maze(root / RUNS_SUBDIR / str(run))
                    written.append(plot_map_row(snaps, root / "plots" / "maps" / f"{run}.png",
                                                title=f"{run}: the map (Fig. 8 style)"))
                    break
    return written
