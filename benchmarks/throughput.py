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

Gradient steps (``--grad``): the backbone's ``train()`` (gsrl's DDPG + HER with its defaults:
input normaliser, target clipping, action L2, fused Adam, the fast update of
:mod:`gsrl.sb3.her_update`) against SB3's stock ``DDPG`` + ``HerReplayBuffer`` with SB3's own
``VecNormalize`` at the same settings (3 x 256 ReLU, batch 256, HER future 4), both with replay
buffers filled from the same random-action steps, timed in alternating rounds in one process
so both see the same machine load::

    python benchmarks/throughput.py --grad --threads 1,2 --train-envs none --envs ""
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3 import DDPG, HerReplayBuffer
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.noise import NormalActionNoise
from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

from gsrl.config import TrainConfig, apply_overrides, build_config
from gsrl.envs.presets import available_presets, make_env, robotics_available
from gsrl.train import build_agent, train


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


def _fill(model, steps: int, seed: int) -> None:
    """``steps`` random-action env steps into the model's buffer, no gradient steps."""
    model.learning_starts = steps + 1
    model.gradient_steps = 0
    model.learn(steps, reset_num_timesteps=True)


def gradient_steps_per_second(env_id: str, threads: int, rounds: int = 12, steps: int = 100,
                              fill: int = 4000, seed: int = 0) -> dict[str, float]:
    """Gradient steps per second of gsrl's backbone and of SB3's stock DDPG + HER.

    :return: ``{"gsrl": ..., "sb3": ...}`` steps/s over all rounds, and ``"ratio"``: the median
        over rounds of SB3's time / gsrl's time
    """
    th.set_num_threads(threads)
    config = apply_overrides(TrainConfig(), {"env": env_id, "algo": "her", "seed": seed,
                                             "progress_bar": False}).validate()
    ours = build_agent(config).model
    venv = VecNormalize(DummyVecEnv([lambda: Monitor(make_env(env_id))]), norm_reward=False,
                        norm_obs_keys=["observation", "achieved_goal", "desired_goal"])
    dim = int(np.prod(venv.action_space.shape))
    stock = DDPG("MultiInputPolicy", venv, learning_rate=config.learning_rate,
                 buffer_size=config.buffer_size, batch_size=config.batch_size,
                 gamma=config.gamma, tau=config.tau, train_freq=(1, "episode"),
                 replay_buffer_class=HerReplayBuffer,
                 replay_buffer_kwargs={"n_sampled_goal": 4, "goal_selection_strategy": "future"},
                 policy_kwargs={"net_arch": list(config.net_arch),
                                "activation_fn": th.nn.ReLU},
                 action_noise=NormalActionNoise(np.zeros(dim), 0.2 * np.ones(dim)), seed=seed)
    models = {"gsrl": ours, "sb3": stock}
    for model in models.values():
        _fill(model, fill, seed)
        model.train(gradient_steps=10, batch_size=config.batch_size)   # warm-up
    seconds: dict[str, list[float]] = {name: [] for name in models}
    for _ in range(rounds):
        for name, model in models.items():
            start = time.perf_counter()
            model.train(gradient_steps=steps, batch_size=config.batch_size)
            seconds[name].append(time.perf_counter() - start)
    out = {name: rounds * steps / sum(s) for name, s in seconds.items()}
    # the machine's speed drifts (a shared VM): the median of the per-round ratios, each from
    # two neighbouring timings, is steadier than the ratio of the totals
    out["ratio"] = float(np.median(np.array(seconds["sb3"]) / np.array(seconds["gsrl"])))
    return out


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
    parser.add_argument("--grad", action="store_true",
                        help="gradient steps/s of the backbone vs SB3's stock DDPG + HER")
    parser.add_argument("--grad-env", default="PointMaze-U")
    args = parser.parse_args()

    results: dict[str, dict[str, float]] = {"raw": {}, "train": {}, "grad": {}}
    if args.grad:
        print("| threads | gsrl grad steps/s | SB3 DDPG+HER grad steps/s "
              "| speed-up (median of rounds) |\n| ---: | ---: | ---: | ---: |")
        for threads in [int(t) for t in args.threads.split(",")]:
            r = gradient_steps_per_second(args.grad_env, threads)
            results["grad"][f"threads={threads}"] = r["ratio"]
            print(f"| {threads} | {r['gsrl']:.1f} | {r['sb3']:.1f} | {r['ratio']:.2f}x |",
                  flush=True)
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
