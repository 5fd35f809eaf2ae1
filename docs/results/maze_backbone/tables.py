"""Per-seed table of a backbone sweep: steps to 0.9 (as evaluated, and the policy alone for
GSRL), graph nodes after 50 / 100 / last episodes, and whether the map froze.

    python tables.py SWEEP_DIR [SWEEP_DIR ...]  > table.md

"Froze": the map gained fewer than 5 nodes over the second half of the run's episodes while
the real target was never reached in an evaluation (the graph is the run's GSRL map, or HER's
passive map on the same discretiser).
"""

from __future__ import annotations

import csv
import statistics
import sys
from collections import defaultdict
from pathlib import Path


def _k(steps: float) -> str:
    return "never" if steps == float("inf") else f"{steps / 1000:g}k"


def _steps_to(rows: list[dict[str, str]], key: str, level: float = 0.9) -> float:
    for r in rows:
        v = r.get(key, "")
        if v not in ("", None) and float(v) >= level:
            return float(r["time/total_timesteps"])
    return float("inf")


def _nodes(rows: list[dict[str, str]]) -> list[tuple[int, int]]:
    return [(int(float(r["rollout/episodes"])), int(float(r["graph/nodes"]))) for r in rows
            if r.get("graph/nodes") and r.get("rollout/episodes")]


def _nodes_at(curve: list[tuple[int, int]], episode: int) -> int | None:
    before = [n for e, n in curve if e <= episode]
    return before[-1] if before else None


def run_row(run: Path) -> dict[str, object]:
    with (run / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    curve = _nodes(rows)
    last_ep = curve[-1][0]
    half = _nodes_at(curve, last_ep // 2) or 0
    planning = _steps_to(rows, "eval/success_rate")
    alone = _steps_to(rows, "eval_policy/success_rate") if any(
        r.get("eval_policy/success_rate") for r in rows) else None
    return {"planning": planning, "alone": alone, "n50": _nodes_at(curve, 50),
            "n100": _nodes_at(curve, 100), "last": curve[-1][1], "episodes": last_ep,
            "froze": curve[-1][1] - half < 5 and planning == float("inf")}


def main(sweeps: list[str]) -> None:
    print("| env | algo | seeds | steps to 0.9, per seed | seeds at 0.9 | median | "
          "policy alone, per seed | policy alone at 0.9 | median | nodes @50 / @100 ep. "
          "(mean) | nodes at the end, per seed | frozen maps |")
    print("| " + " | ".join(["---"] * 12) + " |")
    for sweep in sweeps:
        groups: dict[tuple[str, str], list[tuple[int, dict[str, object]]]] = defaultdict(list)
        for run in sorted((Path(sweep) / "runs").iterdir()):
            if not (run / "summary.json").is_file():
                continue
            env, algo, seed = run.name.rsplit("__", 2)
            groups[(env, algo)].append((int(seed), run_row(run)))
        for (env, algo), seeds in groups.items():
            seeds.sort()
            rs = [r for _, r in seeds]
            plan = [float(r["planning"]) for r in rs]   # type: ignore[arg-type]
            alone = [r["alone"] for r in rs]
            has_alone = all(a is not None for a in alone)
            cells = [env, algo, str(len(rs)), " / ".join(_k(s) for s in plan),
                     f"{sum(s < float('inf') for s in plan)}/{len(rs)}",
                     _k(statistics.median(plan))]
            if has_alone:
                al = [float(a) for a in alone]   # type: ignore[arg-type]
                cells += [" / ".join(_k(s) for s in al),
                          f"{sum(s < float('inf') for s in al)}/{len(rs)}",
                          _k(statistics.median(al))]
            else:
                cells += ["(as evaluated)", "", ""]
            n50 = [r["n50"] for r in rs if r["n50"] is not None]
            n100 = [r["n100"] for r in rs if r["n100"] is not None]
            cells += [f"{statistics.mean(n50):.0f} / {statistics.mean(n100):.0f}",   # type: ignore[arg-type]
                      " / ".join(str(r["last"]) for r in rs),
                      f"{sum(bool(r['froze']) for r in rs)}/{len(rs)}"]
            print("| " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main(sys.argv[1:])
