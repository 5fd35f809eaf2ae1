"""``gsrl.variant=paper`` is the paper's algorithm as it was before the beyond-the-paper
mechanisms existed: same seed, same behaviour goals, graph and values as the recording in
``tests/data/gsrl_paper_golden.json`` (made with the code of commit cea0dd1, before any of
them, by the same tiny run as below)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import numpy as np
import pytest

from gsrl.config import build_config
from gsrl.train import train

GOLDEN = Path(__file__).parent / "data" / "gsrl_paper_golden.json"
TINY = ["steps=3000", "learning_starts=400", "gradient_steps=2", "batch_size=16",
        "eval_freq=3000", "eval_episodes=1", "net_arch=16,16", "progress_bar=false",
        "gsrl.selector_steps=1", "threads=1",
        "buffer_size=20000", "gamma=0.98"]   # the recording's discount
KEYS = ["graph/nodes", "graph/edges", "graph/boundary", "goal/value", "goal/group",
        "goal/graph_distance_to_target"]


@pytest.mark.parametrize("env_id", ["PointMaze-U-Far", "GridMaze-U-Far"])
def test_the_paper_variant_reproduces_the_recorded_run(env_id: str, tmp_path: Path) -> None:
    golden = json.loads(GOLDEN.read_text())
    config = build_config(None, [*TINY, f"env={env_id}", "algo=gsrl", "seed=1",
                                 "gsrl.variant=paper"])
    result = train(config, tmp_path / "run", echo=False)
    with open(result.run_dir / "progress.csv", newline="") as fh:
        rows = [[r.get(k, "") for k in KEYS] for r in csv.DictReader(fh) if r.get("goal/value")]
    expected = golden[env_id]
    assert len(rows) == len(expected)
    for got, want in zip(rows, expected, strict=True):
        assert got[:3] == want[:3] and got[4:] == want[4:]  # graph sizes, group: exact
        assert float(got[3]) == pytest.approx(float(want[3]), rel=1e-5, abs=1e-6)
    feed = result.model.get_env().envs[0].get_wrapper_attr("feed")
    goals = np.array([list(g) for g in feed.recent_goals])
    np.testing.assert_allclose(goals, np.array(golden[env_id + "/goals"]), atol=1e-5)


def test_a_gsrl_label_naming_a_variant_runs_it() -> None:
    from gsrl.experiments.specs import plan_runs

    specs = {s.algo: s for s in plan_runs(["PointMaze-U"], ["gsrl", "gsrl[paper]",
                                                            "gsrl[NEIGH3]", "gsrl[mine]"],
                                          [0], 100, [], {"gsrl[NEIGH3]": ["gsrl.n_groups=4"]})}
    assert "gsrl.variant=paper" in specs["gsrl[paper]"].sets
    assert not any("variant" in s for s in specs["gsrl"].sets + specs["gsrl[mine]"].sets)
    neigh = specs["gsrl[NEIGH3]"].sets
    assert neigh.index("gsrl.variant=NEIGH3") < neigh.index("gsrl.n_groups=4")  # explicit wins
    paper = build_config(None, list(specs["gsrl[paper]"].sets)).gsrl
    assert (paper.method, paper.certainty, paper.last_candidate, paper.go_explore) == (
        "paper", "degree", "always", 0.0)
