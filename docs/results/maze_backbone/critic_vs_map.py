"""The critic's value of the real target against the map's bound, at each evaluation of a sweep.

    python critic_vs_map.py SWEEP_DIR  > critic_vs_map.md

For each evaluation of the policy alone (GSRL's ``eval_policy/success_rate``; HER's
``eval/success_rate``) this takes the last training episode's ``route/`` figures before it
(logged once the target's cell is on the map): ``route/value_start``, the critic's value of the
target at the start; ``route/value_bound``, the value the start would have if each of the map's
hops to the target took one step, which no policy can beat along the routes the map knows; and
``route/value_rise``, the share of the route's hops along which the value rises. Evaluations are
split into failing (< 0.9) and succeeding (>= 0.9); evaluations before the target was mapped
have no route and are left out.
"""

from __future__ import annotations

import csv
import re
import statistics
import sys
from collections import defaultdict
from pathlib import Path


def main(sweep: Path) -> None:
    groups: dict[tuple[str, bool], list[tuple[float, float]]] = defaultdict(list)
    labels: list[str] = []
    for run in sorted((sweep / "runs").iterdir()):
        m = re.fullmatch(r"(.+?)__(.+)__(\d+)", run.name)
        if not m or not (run / "progress.csv").exists():
            continue
        label = m.group(2)
        if label not in labels:
            labels.append(label)
        with (run / "progress.csv").open() as f:
            rows = list(csv.DictReader(f))
        key = "eval_policy/success_rate" if any(r.get("eval_policy/success_rate")
                                                for r in rows) else "eval/success_rate"
        last = None
        for r in rows:
            if r.get("route/value_start"):
                last = (float(r["route/value_start"]) - float(r["route/value_bound"]),
                        float(r["route/value_rise"]))
            if r.get(key) and last is not None:
                groups[(label, float(r[key]) >= 0.9)].append(last)
    print("| algo | policy alone | evaluations | critic above the map's bound | value - bound, "
          "mean | hops along which the value rises, mean |")
    print("| --- | --- | ---: | ---: | ---: | ---: |")
    for label in labels:
        for ok in (False, True):
            g = groups.get((label, ok), [])
            if not g:
                continue
            over = sum(d > 0 for d, _ in g) / len(g)
            print(f"| {label} | {'succeeds' if ok else 'fails'} | {len(g)} | {over:.2f} | "
                  f"{statistics.mean(d for d, _ in g):+.1f} | "
                  f"{statistics.mean(r for _, r in g):.2f} |")


if __name__ == "__main__":
    main(Path(sys.argv[1]))
