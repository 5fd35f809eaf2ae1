"""Sweep pictures from synthetic logs: learning curves (Fig. 6), exploration curves (App. F.5),
the map rows of a sweep, ``gsrl plot``; and that plotting imports no agent or SB3 code."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import matplotlib.image as mpimg
import numpy as np
import pytest
from typer.testing import CliRunner

from gsrl import plotting
from gsrl.cli import app
from gsrl.plotting import (
    mean_std_on_grid,
    plot_exploration,
    plot_learning_curves,
    plot_sweep,
)
from test_experiments_summary import fake_run
from test_map_snapshot import synthetic_snapshot


def assert_real_picture(path: Path, min_colours: int = 20) -> None:
    """The PNG exists and is not blank: sizeable, many distinct colours, not one flat tone."""
    assert path.is_file() and path.stat().st_size > 10_000, path
    image = mpimg.imread(path)
    assert image.shape[0] > 200 and image.shape[1] > 300
    rgb = image[..., :3].reshape(-1, 3)
    assert len(np.unique((rgb * 255).astype(np.uint8), axis=0)) >= min_colours
    assert rgb.std() > 0.05


@pytest.fixture
def sweep(tmp_path: Path) -> Path:
    root = tmp_path / "sweep"
    rng = np.random.default_rng(0)
    for env in ("PointMaze-U", "PointMaze-S"):
        for algo, speed in (("gsrl", 0.3), ("her", 0.15), ("gsrl[NEIGH3]", 0.25)):
            for seed in range(3):
                x = np.arange(1, 11)
                rates = np.clip(speed * x + rng.normal(0, 0.1, x.size), 0, 1)
                fake_run(root, env, algo, seed, list(rates), eval_every=2000,
                         nodes_per_episode=1.0 + speed + 0.1 * seed)
    (root / "sweep.json").write_text(json.dumps({
        "envs": ["PointMaze-U", "PointMaze-S"], "algos": ["gsrl", "gsrl[NEIGH3]", "her"]}))
    snap_dir = root / "runs" / "PointMaze-U__gsrl__0" / "maps"
    snap_dir.mkdir()
    for n in (10, 50):
        np.savez(snap_dir / f"episode_{n:05d}.npz", **synthetic_snapshot(n, with_groups=True))
    return root


@pytest.fixture
def figures(monkeypatch: pytest.MonkeyPatch) -> list:
    """The matplotlib figures plotting closes, kept to inspect their axes."""
    kept: list = []
    close = plotting.plt.close
    monkeypatch.setattr(plotting.plt, "close", lambda fig: (kept.append(fig), close(fig)))
    return kept


def test_mean_std_on_grid_by_hand() -> None:
    grid, mean, std, count = mean_std_on_grid([(np.array([0.0, 2.0]), np.array([0.0, 1.0])),
                                               (np.array([0.0, 1.0]), np.array([1.0, 1.0]))])
    assert list(grid) == [0.0, 1.0, 2.0]
    assert list(mean) == [0.5, 0.75, 1.0]  # at x=2 only the first curve is defined
    assert list(count) == [2, 2, 1]
    assert std[0] == pytest.approx(0.5) and std[2] == 0.0


def test_sweep_plots_are_real_pictures(sweep: Path) -> None:
    curves = plot_learning_curves(sweep)
    assert curves == sweep / "plots" / "learning_curves.png"
    assert_real_picture(curves)
    exploration = plot_exploration(sweep, sweep / "x.png")
    assert_real_picture(exploration)
    written = plot_sweep(sweep)
    assert sweep / "plots" / "maps" / "PointMaze-U__gsrl__0.png" in written
    for path in written:
        assert_real_picture(path)


def test_gsrl_plot_redraws_tables_and_pictures(sweep: Path) -> None:
    result = CliRunner().invoke(app, ["plot", str(sweep)])
    assert result.exit_code == 0, result.stdout + result.stderr
    for name in ("summary.csv", "summary.md", "plots/learning_curves.png",
                 "plots/exploration.png", "plots/maps/PointMaze-U__gsrl__0.png"):
        assert (sweep / name).is_file(), name
    md = (sweep / "summary.md").read_text()
    assert md.index("`gsrl[NEIGH3]`") < md.index("`her`")  # the planned algo order


def test_plots_of_an_empty_sweep_say_so(tmp_path: Path) -> None:
    (tmp_path / "runs").mkdir()
    assert plot_learning_curves(tmp_path).is_file()
    assert plot_exploration(tmp_path).is_file()


def test_plotting_imports_no_agent_code(sweep: Path) -> None:
    code = ("import sys; import gsrl.plotting as p; p.plot_sweep(sys.argv[1]); "
            "bad = [m for m in ('torch', 'stable_baselines3', 'gsrl.agent', 'gsrl.sb3', "
            "'gsrl.proposers', 'gsrl.train') if m in sys.modules]; "
            "assert not bad, bad")
    p = subprocess.run([sys.executable, "-c", code, str(sweep)], capture_output=True,
                       text=True, timeout=120, env={**os.environ, "PYTHONWARNINGS": "ignore"})
    assert p.returncode == 0, p.stderr


def test_runs_without_evaluation_are_named_not_drawn(tmp_path: Path, figures: list) -> None:
    """A finished run that logged no evaluation is left out of the curves and named
    on the panel; a sweep of only such runs still gets its pictures."""
    root = tmp_path / "sweep"
    fake_run(root, "PointMaze-U", "her", 0, [])
    fake_run(root, "PointMaze-U", "gsrl", 0, [])
    fake_run(root, "PointMaze-U", "gsrl", 1, [0.2, 0.6])
    assert plot_learning_curves(root).is_file()
    texts = [t.get_text() for ax in figures[0].axes for t in ax.texts]
    assert any("without evaluation" in t and "her (1 of 1)" in t and "gsrl (1 of 2)" in t
               for t in texts), texts
    assert plot_sweep(root)
    for run in ("PointMaze-U__gsrl__1", "PointMaze-U__gsrl__0"):
        (root / "runs" / run / "summary.json").unlink()
    assert plot_learning_curves(tmp_path / "sweep").is_file()  # only the unevaluated her left


def test_settings_on_two_methods_get_a_panel_per_method(tmp_path: Path, figures: list) -> None:
    """The ablation presets' sweeps (``gsrl[X]`` on the default, ``gsrl[paper+X]`` on the
    paper's algorithm): one panel per method, a setting in the same colour in both."""
    root = tmp_path / "sweep"
    labels = ["gsrl[NOGroup]", "gsrl[NEIGH3]", "gsrl[paper+NOGroup]", "gsrl[paper+NEIGH3]"]
    for i, algo in enumerate(labels):
        for seed in range(2):
            fake_run(root, "PointMaze-U", algo, seed, [0.1 * i, 0.2 * i + 0.1 * seed])
    (root / "sweep.json").write_text(json.dumps({"envs": ["PointMaze-U"], "algos": labels}))
    assert_real_picture(plot_learning_curves(root), min_colours=10)
    axes = [ax for ax in figures[0].axes if ax.get_visible()]
    assert [ax.get_title() for ax in axes] == ["PointMaze-U: the default GSRL",
                                               "PointMaze-U: the paper's GSRL"]
    drawn = [{line.get_label().split(" (")[0]: line.get_color() for line in ax.get_lines()
              if not line.get_label().startswith("_")} for ax in axes]
    assert list(drawn[0]) == labels[:2] and list(drawn[1]) == labels[2:]
    assert drawn[0]["gsrl[NEIGH3]"] == drawn[1]["gsrl[paper+NEIGH3]"]
    assert drawn[0]["gsrl[NOGroup]"] != drawn[0]["gsrl[NEIGH3]"]
    # the asymptote line of gsrl[paper+NEIGH3]: the mean over seeds of its evaluations
    dashed = [line for line in axes[1].get_lines() if line.get_linestyle() == "--"]
    assert dashed[1].get_ydata()[0] == pytest.approx(np.mean([(0.3 + 0.6) / 2, (0.3 + 0.7) / 2]))


def test_planning_methods_get_a_panel_of_every_policy_alone(tmp_path: Path,
                                                             figures: list) -> None:
    """Fig. 6(a)'s sweep: GSRL plans at test time, HER does not. One panel draws each method as
    evaluated (GSRL planning), the other every policy alone (GSRL's policy, HER again), each
    method in one colour in both."""
    root = tmp_path / "sweep"
    for seed in range(2):
        fake_run(root, "PointMaze-U", "gsrl", seed, [0.5, 1.0], policy_rates=[0.0, 0.4])
        fake_run(root, "PointMaze-U", "her", seed, [0.2, 0.6])
    (root / "sweep.json").write_text(json.dumps({"envs": ["PointMaze-U"],
                                                 "algos": ["gsrl", "her"]}))
    assert_real_picture(plot_learning_curves(root), min_colours=10)
    axes = [ax for ax in figures[0].axes if ax.get_visible()]
    assert [ax.get_title() for ax in axes] == ["PointMaze-U: as each method is evaluated",
                                               "PointMaze-U: the policies alone"]
    drawn = [{line.get_label().split(" (n=")[0]: line for line in ax.get_lines()
              if not line.get_label().startswith("_")} for ax in axes]
    assert list(drawn[0]) == ["gsrl", "her"]
    assert list(drawn[1]) == ["gsrl (policy alone)", "her"]
    assert drawn[0]["gsrl"].get_color() == drawn[1]["gsrl (policy alone)"].get_color()
    assert drawn[0]["her"].get_color() == drawn[1]["her"].get_color()
    assert list(drawn[1]["gsrl (policy alone)"].get_ydata()) == [0.0, 0.4]
    assert list(drawn[0]["gsrl"].get_ydata()) == [0.5, 1.0]


def test_long_labels_get_a_legend_column_each(tmp_path: Path, figures: list) -> None:
    """Two legend columns under a panel while every label fits half its width; one when a label
    is too long, so that no legend runs into the next panel's."""
    assert plotting.legend_columns(["her (n=5, asym. 1.00)", "gsrl (n=5, asym. 1.00)"], 2) == 2
    assert plotting.legend_columns(["x" * 23], 2) == 1
    assert plotting.legend_columns(["x" * 22], 2) == 2
    assert plotting.legend_columns([], 2) == 2
    root = tmp_path / "sweep"
    labels = ["her", "gsrl", "gsrl[norm+clip+unmapped50]"]
    for algo in labels:
        for seed in range(2):
            fake_run(root, "PointMaze-U", algo, seed, [0.2, 0.6],
                     policy_rates=None if algo == "her" else [0.0, 0.4])
    (root / "sweep.json").write_text(json.dumps({"envs": ["PointMaze-U"], "algos": labels}))
    plot_learning_curves(root)
    axes = [ax for ax in figures[0].axes if ax.get_visible()]
    assert [ax.get_legend()._ncols for ax in axes] == [1, 1]
