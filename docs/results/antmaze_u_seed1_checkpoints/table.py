"""The table of this folder's README: each run's own evaluations (progress.csv) beside
`waypoints.py`'s evaluation of its checkpoint at the same step.

    python docs/results/antmaze_u_seed1_checkpoints/table.py EVALS LABEL=RUN_DIR ... [--plot PNG]

``EVALS`` holds one `waypoints.py` output per run and checkpoint, named ``LABEL__kK.md`` for
the checkpoint nearest ``K x 50k`` steps; the rows are the steps ``K x 50k`` for which any run
has an output or an evaluation, the columns those with a value in any row.
"""

from __future__ import annotations

import argparse
import csv
import re
from pathlib import Path

ROWS = {"the goal alone": "alone", "hand waypoints round the wall": "hand",
        "the map's waypoints": "planner"}


def own_evals(run_dir: Path) -> dict[int, tuple[str, str, str]]:
    """``{K: (eval/success_rate, eval_policy/success_rate, graph/nodes)}`` of a run's
    progress.csv, at the evaluation nearest ``K x 50k`` steps."""
    out: dict[int, tuple[str, str, str]] = {}
    nodes = ""
    with open(run_dir / "progress.csv", newline="") as fh:
        for row in csv.DictReader(fh):
            nodes = row.get("graph/nodes") or nodes
            if row.get("eval/success_rate", "") == "":
                continue
            k = round(float(row["time/total_timesteps"]) / 50_000)
            out[k] = (row["eval/success_rate"], row.get("eval_policy/success_rate", ""),
                      f"{float(nodes):.0f}" if nodes else "")
    return out


def read_output(path: Path) -> dict[str, str]:
    """``{"alone"|"hand"|"planner": success}`` of one `waypoints.py` output."""
    out = {}
    for line in path.read_text().splitlines():
        cells = [c.strip() for c in line.strip("|").split("|")]
        for start, name in ROWS.items():
            if cells and cells[0].startswith(start) and len(cells) > 1:
                out[name] = cells[1]
    return out


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("evals", type=Path)
    parser.add_argument("runs", nargs="+", help="LABEL=RUN_DIR")
    parser.add_argument("--plot", type=Path, help="also draw the success columns against steps")
    args = parser.parse_args()
    runs = [tuple(r.split("=", 1)) for r in args.runs]
    table: dict[int, list[str]] = {}
    for i, (label, run_dir) in enumerate(runs):
        own = own_evals(Path(run_dir))
        outputs = {int(m.group(1)): read_output(p) for p in args.evals.glob(f"{label}__k*.md")
                   if (m := re.fullmatch(rf"{re.escape(label)}__k(\d+)\.md", p.name))}
        for k in set(own) | set(outputs):
            row = table.setdefault(k, [""] * (6 * len(runs)))
            ev, alone, nodes = own.get(k, ("", "", ""))
            got = outputs.get(k, {})
            row[6 * i:6 * i + 6] = [ev, alone, got.get("alone", ""), got.get("hand", ""),
                                    got.get("planner", ""), nodes]
    head = [f"{label}: {c}" for label, _ in runs
            for c in ("own eval", "own eval, policy alone", "goal alone", "hand waypoints",
                      "ant planner", "graph nodes")]
    shown = [i for i in range(len(head)) if any(row[i] for row in table.values())]
    print("| step | " + " | ".join(head[i] for i in shown) + " |")
    print("| --- |" + " --- |" * len(shown))
    for k in sorted(table):
        print(f"| {k * 50}k | " + " | ".join(table[k][i] for i in shown) + " |")
    if args.plot:
        plot(table, head, args.plot)


def plot(table: dict[int, list[str]], head: list[str], path: Path) -> None:
    """Each success column (not graph nodes) against env steps, one line per column."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 4.5))
    for i, name in enumerate(head):
        points = [(k * 50, float(row[i])) for k, row in sorted(table.items()) if row[i]]
        if points and not name.endswith("graph nodes"):
            ax.plot(*zip(*points, strict=True), marker="o", ms=3, label=name,
                    ls="-" if name.startswith(head[0].split(":")[0]) else "--")
    ax.set_xlabel("env steps (thousands)")
    ax.set_ylabel("far-task success")
    ax.set_ylim(-0.03, 1.03)
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)


if __name__ == "__main__":
    main()
