"""GSRL vs HER side by side (not a test): same env, backbone, settings and seeds.

Usage::

    python benchmarks/gsrl_vs_her.py --env PointMaze-U-Far --seeds 3 --steps 50000 \
        --out /tmp/gsrl_vs_her [--algos gsrl,her] [--set gsrl.variant=NEIGH3 ...]

Runs are paired by seed and executed two at a time (one torch thread each), so each GSRL run
shares the machine with the HER run of the same seed: the wall-clock ratio GSRL/HER per env
step is measured under the same load. Prints a markdown table (median over seeds, with
min-max) and writes ``OUT/results.json``. Each run directory holds its full logs.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing as mp
from pathlib import Path
from typing import Any

import numpy as np


def _run(job: tuple[str, str, int, int, int, list[str], str]) -> dict[str, Any]:
    env, algo, seed, steps, eval_freq, sets, out = job
    from gsrl.config import build_config
    from gsrl.train import train

    config = build_config(None, [*sets, f"eval_freq={eval_freq}", "threads=1",
                                 "progress_bar=false"], env=env, algo=algo, steps=steps,
                          seed=seed)
    result = train(config, Path(out) / f"{env}__{algo}__{seed}", overwrite=True, echo=True)
    return result.summary


def _stat(values: list[float | None]) -> str:
    finite = [v for v in values if v is not None and not math.isnan(v)]
    if not finite:
        return f"never (0/{len(values)})"
    med = float(np.median(finite))
    spread = f"{min(finite):.3g}-{max(finite):.3g}"
    reached = f" ({len(finite)}/{len(values)})" if len(finite) < len(values) else ""
    return f"{med:.3g} [{spread}]{reached}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="PointMaze-U-Far")
    parser.add_argument("--algos", default="gsrl,her")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--steps", type=int, default=50_000)
    parser.add_argument("--eval-freq", type=int, default=2500)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--set", dest="sets", action="append", default=[],
                        help="config override key=value for every run (repeatable)")
    parser.add_argument("--out", type=Path, default=Path("runs/gsrl_vs_her"))
    args = parser.parse_args()

    algos = args.algos.split(",")
    jobs = [(args.env, algo, seed, args.steps, args.eval_freq, args.sets, str(args.out))
            for seed in range(args.seeds) for algo in algos]
    args.out.mkdir(parents=True, exist_ok=True)
    with mp.get_context("spawn").Pool(args.workers) as pool:
        summaries = pool.map(_run, jobs, chunksize=1)
    by_algo: dict[str, list[dict[str, Any]]] = {a: [] for a in algos}
    for s in summaries:
        by_algo[s["algo"]].append(s)

    print(f"\n{args.env}, {args.seeds} seeds, {args.steps} env steps, eval every "
          f"{args.eval_freq}; median [min-max] over seeds\n")
    print("| algo | steps to 0.5 | steps to 0.9 | final success | best success | "
          "ms per env step |\n| --- | --- | --- | --- | --- | --- |")
    for algo, rows in by_algo.items():
        print(f"| {algo} | {_stat([r['steps_to_0.5'] for r in rows])} | "
              f"{_stat([r['steps_to_0.9'] for r in rows])} | "
              f"{_stat([r['final_success'] for r in rows])} | "
              f"{_stat([r['best_success'] for r in rows])} | "
              f"{_stat([1000 * r['seconds_per_env_step'] for r in rows])} |")
    if "gsrl" in by_algo and "her" in by_algo:
        ratios = [g["seconds_per_env_step"] / h["seconds_per_env_step"]
                  for g, h in zip(by_algo["gsrl"], by_algo["her"], strict=True)]
        print(f"\nwall-clock per env step, GSRL/HER (paired by seed): {_stat(ratios)}")
    (args.out / "results.json").write_text(json.dumps(summaries, indent=2))


if __name__ == "__main__":
    main()
