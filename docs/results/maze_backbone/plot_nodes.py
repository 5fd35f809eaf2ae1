"""Graph nodes vs training episodes, one line per seed, one panel per algorithm label.

    python plot_nodes.py SWEEP_DIR OUT.png [LABEL ...]
"""

from __future__ import annotations

import csv
import sys
from collections import defaultdict
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt


def main(sweep: str, out: str, labels: list[str]) -> None:
    curves: dict[str, list[tuple[int, list[int], list[int]]]] = defaultdict(list)
    for run in sorted((Path(sweep) / "runs").iterdir()):
        if not (run / "summary.json").is_file():
            continue
        _env, algo, seed = run.name.rsplit("__", 2)
        with (run / "progress.csv").open() as f:
            rows = [r for r in csv.DictReader(f)
                    if r.get("graph/nodes") and r.get("rollout/episodes")]
        curves[algo].append((int(seed), [int(float(r["rollout/episodes"])) for r in rows],
                             [int(float(r["graph/nodes"])) for r in rows]))
    labels = labels or sorted(curves)
    cols = min(4, len(labels))
    rows_n = (len(labels) + cols - 1) // cols
    fig, axes = plt.subplots(rows_n, cols, figsize=(3.4 * cols, 2.8 * rows_n), sharex=True,
                             sharey=True, squeeze=False, dpi=100)
    for ax, label in zip(axes.flat, labels, strict=False):
        for seed, eps, nodes in sorted(curves.get(label, [])):
            ax.plot(eps, nodes, label=f"seed {seed}")
        ax.set_title(label, fontsize=10)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="lower right")
    for ax in axes[-1]:
        ax.set_xlabel("training episodes")
    for ax in axes[:, 0]:
        ax.set_ylabel("graph nodes")
    for ax in list(axes.flat)[len(labels):]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(out)


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], sys.argv[3:])
