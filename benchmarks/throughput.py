"""Throughput benchmark (not a test): raw env steps/s, and end-to-end training steps/s.

Usage::

    python benchmarks/throughput.py                      # every available env, her, 1 thread
    python benchmarks/throughput.py --envs PointMaze-U --train-steps 6000 --threads 1,2
    python benchmarks/throughput.py --envs FetchPush,AntMaze-U --train-envs FetchPush \\
        --algos her,gsrl                                 # the MuJoCo tasks (mujoco extra)

Raw: random actions, auto-reset, no agent (``--envs``: default every id of ``gsrl envs``; any
Gymnasium-Robotics id such as ``FetchReach-v4`` works too). Training: ``gsrl.train.train`` end
to end (collection + 50 gradient steps per episode, evaluations disabled), reported as env steps
per wall-clock second, warm-up included (``--train-envs``: default the U-mazes plus, with the
mujoco extra, AntMaze-U and FetchPush). Numbers go to stdout as a markdown table and, with
``--json FILE``, to a JSON file so later work can compare against them.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

from gsrl.config import apply_overrides, build_config
from gsrl.envs.presets import available_presets, make_env, robotics_available
from gsrl.train import train


def raw_steps_per_second(env_id: str, steps: int, seed: int = 0) -> float:
    """Random-action env steps per second, resets included."""
    env = make_env(env_id)
    env.reset(seed=seed)
    env.action_space.seed(seed)
    actions = [env.action_space.sample() for _ in range(steps)]
    start = time.perf_counter()
    for a in actions:
        _obs, _r, terminated, truncated, _info = env.step(a)
        if terminated or truncated:
            env.reset()
    seconds = time.perf_counter() - start
    env.close()
    return steps / seconds


def train_steps_per_second(env_id: str, algo: str, steps: int, threads: int,
                           seed: int = 0) -> float:
    """End-to-end ``gsrl train`` env steps per second (evaluation switched off)."""
    config = build_config(None, [], env=env_id, algo=algo, steps=steps, seed=seed,
                          progress_bar=False)
    config = apply_overrides(config, {"threads": threads, "eval_freq": 10 * steps})
    with tempfile.TemporaryDirectory() as tmp:
        result = train(config, Path(tmp) / "run", echo=False)
    return steps / result.summary["wall_clock_seconds"]


def main() -> None:
    train_default = "PointMaze-U,GridMaze-U" + (",AntMaze-U,FetchPush"
                                                if robotics_available() else "")
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", default=",".join(available_presets()),
                        help="comma-separated env ids for the raw measurement")
    parser.add_argument("--algos", default="her", help="comma-separated algos for training")
    parser.add_argument("--raw-steps", type=int, default=20_000)
    parser.add_argument("--train-steps", type=int, default=6_000)
    parser.add_argument("--train-envs", default=train_default,
                        help="envs for the (slow) training measurement; 'none' to skip")
    parser.add_argument("--threads", default="1", help="comma-separated torch thread counts")
    parser.add_argument("--json", type=Path, default=None)
    args = parser.parse_args()

    results: dict[str, dict[str, float]] = {"raw": {}, "train": {}}
    print("| env | raw env steps/s |\n| --- | ---: |")
    for env_id in [e for e in args.envs.split(",") if e]:
        sps = raw_steps_per_second(env_id, args.raw_steps)
        results["raw"][env_id] = sps
        print(f"| {env_id} | {sps:,.0f} |", flush=True)
    if args.train_envs != "none":
        print("\n| env | algo | threads | train env steps/s |\n| --- | --- | ---: | ---: |")
        for env_id in [e for e in args.train_envs.split(",") if e]:
            for algo in args.algos.split(","):
                for threads in [int(t) for t in args.threads.split(",")]:
                    sps = train_steps_per_second(env_id, algo, args.train_steps, threads)
                    results["train"][f"{env_id}/{algo}/threads={threads}"] = sps
                    print(f"| {env_id} | {algo} | {threads} | {sps:,.1f} |", flush=True)
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
