"""Where a MuJoCo env step of training goes, and end-to-end training env steps/s (not a test).

Usage::

    python benchmarks/mujoco_steps.py                        # FetchPush and AntMaze-U-Far
    python benchmarks/mujoco_steps.py --envs FetchPush --algos her --steps 8000

Three parts, each printed as a markdown table:

1. **End to end**: ``gsrl train`` on each env with its recipe (evaluation switched off), as
   separate processes: one run alone with the default threads (2), one alone with one torch
   thread, and two runs side by side with one thread each (how a sweep runs them). The rate is
   the slope of ``time/total_timesteps`` over ``time/time_elapsed`` in ``progress.csv`` after
   the warm-up (``learning_starts`` random steps), so imports and env construction are left out.
2. **Per-step costs** (microseconds, one thread): the policy's action for one env (SB3's
   ``predict``, and its forward pass alone), the input normaliser's work per step, the env
   step with and without gsrl's wrappers and SB3's ``VecNormalize``, and one gradient step of
   the recipe's batch, per env step (the recipe's gradient steps per episode / episode length).
3. **Arithmetic rate**: the gradient step's floating-point operations per second against a
   plain matrix product of the networks' size on the same core (the core's practical peak).

Runs that share the machine with anything else give shares, not rates: run it on an idle
machine.
"""

from __future__ import annotations

import argparse
import csv
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch as th

from gsrl.config import build_config
from gsrl.sb3.normalize import find_normaliser
from gsrl.train import build_agent

GSRL = [sys.executable, "-m", "gsrl.cli"]


def _slope(progress: Path, after: int) -> float:
    """Env steps per second: least-squares slope of steps over elapsed seconds, rows past
    ``after`` steps (SB3 logs whole seconds, so a slope over many rows, not two end points)."""
    rows = list(csv.DictReader(progress.open()))
    pts = [(float(r["time/time_elapsed"]), float(r["time/total_timesteps"])) for r in rows
           if r.get("time/total_timesteps") and float(r["time/total_timesteps"]) > after]
    t, s = np.array(pts).T
    return float(np.polyfit(t, s, 1)[0])


def _start(env_id: str, algo: str, steps: int, threads: int | None, out: Path) -> subprocess.Popen:
    cmd = [*GSRL, "train", "--env", env_id, "--algo", algo, "--steps", str(steps),
           "--out", str(out), "--set", "progress_bar=false", "--set", f"eval_freq={10 * steps}"]
    if threads is not None:
        cmd += ["--set", f"threads={threads}"]
    return subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def end_to_end(env_id: str, algo: str, steps: int, after: int) -> dict[str, float]:
    """Env steps/s of ``gsrl train``: alone (default threads), alone (1 thread), and each of
    two runs side by side (1 thread each, the mean of the two)."""
    rates: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for mode, n, threads in (("alone, 2 threads", 1, None), ("alone, 1 thread", 1, 1),
                                 ("2 side by side, 1 thread each", 2, 1)):
            outs = [Path(tmp) / f"{mode[:5]}{n}{threads}_{i}" for i in range(n)]
            procs = [_start(env_id, algo, steps, threads, out) for out in outs]
            for proc in procs:
                _, err = proc.communicate()
                if proc.returncode:
                    raise SystemExit(f"gsrl train failed: {err.decode()[-500:]}")
            rates[mode] = float(np.mean([_slope(next(out.rglob("progress.csv")), after)
                                          for out in outs]))
    return rates


def _per_call_us(fn, n: int) -> float:
    for _ in range(max(10, n // 20)):
        fn()
    start = time.perf_counter()
    for _ in range(n):
        fn()
    return (time.perf_counter() - start) / n * 1e6


def step_costs(env_id: str, algo: str, fill: int = 3000) -> dict[str, float]:
    """Microseconds per env step of each part of a training step (one torch thread)."""
    th.set_num_threads(1)
    config = build_config(None, [], env=env_id, algo=algo, steps=fill, seed=0,
                          progress_bar=False)
    model = build_agent(config).model
    model.learning_starts = fill + 1          # fill the buffer with random steps only
    model.learn(fill)
    venv = model.get_env()
    obs = venv.reset()
    policy = model.policy
    obs_tensor, _ = policy.obs_to_tensor(obs)
    action = np.zeros((1, *venv.action_space.shape), dtype=np.float32)
    out: dict[str, float] = {}
    out["action: SB3 predict"] = _per_call_us(lambda: policy.predict(obs, deterministic=True),
                                              2000)

    def forward() -> None:
        with th.no_grad():
            policy._predict(obs_tensor, deterministic=True)
    out["action: the actor's forward pass alone"] = _per_call_us(forward, 2000)
    norm = find_normaliser(venv)
    inner = norm.venv if norm is not None else venv
    if norm is not None:
        raw = norm.get_original_obs()

        def normaliser_step() -> None:
            for key, rms in norm.obs_rms.items():
                rms.update(raw[key])
            norm._update_reward(np.zeros(1))
            norm.normalize_obs(raw)
            norm.get_original_obs()
        out["normaliser (statistics, normalise, copies)"] = _per_call_us(normaliser_step, 2000)
    out["env step: VecEnv, gsrl's wrappers, Monitor, env"] = _per_call_us(
        lambda: inner.step(action), 500)
    base = inner.envs[0].unwrapped
    base.reset(seed=0)
    raw_action = action[0]
    out["env step: the env alone (physics, observation, reward)"] = _per_call_us(
        lambda: base.step(raw_action), 500)
    grad_per_step = config.gradient_steps / config.train_episode_steps
    start = time.perf_counter()
    model.train(gradient_steps=20, batch_size=config.batch_size)
    per_update = (time.perf_counter() - start) / 20
    out[f"gradient steps ({config.gradient_steps} of batch {config.batch_size} per "
        f"{config.train_episode_steps}-step episode)"] = per_update * grad_per_step * 1e6
    out["_seconds_per_update"] = per_update
    out["_flops_per_update"] = update_flops(model, config.batch_size)
    return out


def update_flops(model, batch: int) -> float:
    """Multiply-adds x 2 of one DDPG gradient step: forward passes of the target actor, the
    target critic, the critic (twice: its loss and the actor's), the actor; backward passes
    cost twice their forward (weights and inputs), the critic's own backward once more
    for its weights, the actor's loss back through the critic for its inputs only."""
    def linear_macs(net) -> int:
        return sum(m.in_features * m.out_features for m in net.modules()
                   if isinstance(m, th.nn.Linear))
    actor = linear_macs(model.policy.actor.mu)
    critic = linear_macs(model.policy.critic.q_networks[0])
    forward = 2 * actor + 3 * critic          # targets: actor + critic; critic; actor + critic
    backward = 2 * critic + (critic + 2 * actor)   # critic loss; actor loss through the critic
    return 2.0 * batch * (forward + backward)


def matmul_peak(batch: int, width: int, seconds: float = 2.0) -> float:
    """FLOP/s of ``(batch x width) @ (width x width)`` on one thread."""
    th.set_num_threads(1)
    a, b = th.randn(batch, width), th.randn(width, width)
    for _ in range(20):
        a @ b
    n, start = 0, time.perf_counter()
    while time.perf_counter() - start < seconds:
        a @ b
        n += 1
    return 2.0 * batch * width * width * n / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--envs", default="FetchPush,AntMaze-U-Far")
    parser.add_argument("--algos", default="her,gsrl")
    parser.add_argument("--steps", type=int, default=6000,
                        help="env steps of each end-to-end run (the rate is taken after 2000)")
    parser.add_argument("--skip-end-to-end", action="store_true")
    args = parser.parse_args()
    os.environ.setdefault("MUJOCO_GL", "egl")
    envs, algos = args.envs.split(","), args.algos.split(",")
    if not args.skip_end_to_end:
        print("| env | algo | alone, 2 threads | alone, 1 thread | 2 side by side, 1 thread "
              "each |\n| --- | --- | ---: | ---: | ---: |", flush=True)
        for env_id in envs:
            for algo in algos:
                r = end_to_end(env_id, algo, args.steps, after=2000)
                print(f"| {env_id} | {algo} | " + " | ".join(f"{v:,.0f}" for v in r.values())
                      + " |", flush=True)
    for env_id in envs:
        costs = step_costs(env_id, "her")
        seconds, flops = costs.pop("_seconds_per_update"), costs.pop("_flops_per_update")
        print(f"\n{env_id}, HER, one thread: microseconds per env step\n\n| part | us |\n"
              "| --- | ---: |")
        for part, us in costs.items():
            print(f"| {part} | {us:,.0f} |")
        config = build_config(None, [], env=env_id, algo="her")
        width = max(config.net_arch)
        peak = matmul_peak(config.batch_size, width)
        print(f"\ngradient step: {flops / 1e9:.2f} GFLOP in {seconds * 1e3:.1f} ms = "
              f"{flops / seconds / 1e9:.0f} GFLOP/s; a {config.batch_size} x {width} x {width} "
              f"matrix product on this core: {peak / 1e9:.0f} GFLOP/s "
              f"({flops / seconds / peak:.0%} of it)", flush=True)


if __name__ == "__main__":
    main()
