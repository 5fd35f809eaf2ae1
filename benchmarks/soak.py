"""Soak benchmark (not a test): memory stays bounded on a run far longer than the replay buffer.

Usage::

    python benchmarks/soak.py                                   # GSRL, PointMaze-U, 60k steps
    python benchmarks/soak.py --buffer-size 5000 --steps 100000 --every 2500 --csv soak.csv

Trains GSRL (``gsrl.train.build_agent``) for at least 10x the buffer capacity in transitions
with cheap gradient steps (memory is the point, not learning: batch 32, net 64x64, 5 gradient
steps per episode by default; no evaluation, no run directory) and samples, every ``--every``
env steps, from an SB3 callback:

- ``rss_mb`` / ``hwm_mb``: resident set size and its peak so far (``/proc/self/status`` VmRSS,
  VmHWM; ``resource.getrusage`` where ``/proc`` is missing);
- ``nodes``, ``edges``, ``boundary``: the transition graph (bounded by ``K^d`` cells);
- ``index_episodes``: episodes in the buffer's episode index (Eq. 7), ``buffer_episodes``:
  episodes the buffer really holds (finished or in progress), ``span_episodes``: the buffer's
  episode spans (must track the index), ``graph_index_episodes``: the graph's own episode index;
- ``buffer_fill``: stored transitions / capacity; ``selector_labels``: the selector's label FIFO;
- ``py_objects``: live objects tracked by the garbage collector.

Prints a markdown table and a verdict per bound, and writes every sample to ``--csv``.
"""

from __future__ import annotations

import argparse
import csv
import gc
import resource
import time
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import configure
from stable_baselines3.common.off_policy_algorithm import OffPolicyAlgorithm

from gsrl.agent import Agent
from gsrl.config import TrainConfig, apply_overrides
from gsrl.sb3.buffers import RelatedHerReplayBuffer
from gsrl.train import build_agent

COLUMNS = ("step", "seconds", "rss_mb", "hwm_mb", "nodes", "edges", "boundary",
           "index_episodes", "buffer_episodes", "span_episodes", "graph_index_episodes",
           "buffer_fill", "selector_labels", "py_objects")


def memory_mb() -> tuple[float, float]:
    """``(current RSS, peak RSS)`` of this process in MiB."""
    fields: dict[str, float] = {}
    try:
        with open("/proc/self/status") as f:
            for line in f:
                key, _, rest = line.partition(":")
                if key in ("VmRSS", "VmHWM"):
                    fields[key] = float(rest.split()[0]) / 1024.0  # kB -> MiB
    except OSError:
        pass
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # Linux: kB
    return fields.get("VmRSS", peak), fields.get("VmHWM", peak)


class SoakProbe(BaseCallback):
    """Every ``every`` env steps, append one row of memory and size figures to ``rows``.

    :param agent: the agent being trained (its graph feed and proposer are read)
    :param every: env steps between samples
    """

    def __init__(self, agent: Agent, every: int) -> None:
        super().__init__()
        self.agent = agent
        self.every = int(every)
        self.rows: list[dict[str, float]] = []
        self.start = time.perf_counter()

    def _on_training_start(self) -> None:
        self.sample()

    def _on_step(self) -> bool:
        if self.num_timesteps % self.every == 0:
            self.sample()
        return True

    def sample(self) -> None:
        """Record one row (see the module docstring for the columns)."""
        model = self.model
        assert isinstance(model, OffPolicyAlgorithm)
        buffer = model.replay_buffer
        assert isinstance(buffer, RelatedHerReplayBuffer)
        feed = self.agent.feed
        assert feed is not None
        rss, hwm = memory_mb()
        # episodes SB3 can still sample (finished, not being overwritten) + the one in progress
        live = set(np.unique(buffer.episode_of[buffer.ep_length[:, 0] > 0]).tolist())
        if np.any(buffer.episode_of == buffer.next_episode):
            live.add(buffer.next_episode)
        selector = getattr(self.agent.proposer, "selector", None)
        self.rows.append({
            "step": self.num_timesteps,
            "seconds": round(time.perf_counter() - self.start, 1),
            "rss_mb": round(rss, 1),
            "hwm_mb": round(hwm, 1),
            "nodes": feed.graph.n_nodes,
            "edges": feed.graph.n_edges,
            "boundary": feed.graph.n_boundary,
            "index_episodes": len(buffer.episode_index),
            "buffer_episodes": len(live),
            "span_episodes": len(buffer.episode_span),
            "graph_index_episodes": len(feed.graph.episodes),
            "buffer_fill": round(buffer.size() / buffer.buffer_size, 3),
            "selector_labels": len(selector._xs) if selector is not None else 0,
            "py_objects": len(gc.get_objects()),
        })


def run_soak(config: TrainConfig, every: int) -> tuple[list[dict[str, float]], Agent]:
    """Train ``config`` with a :class:`SoakProbe`; return its rows and the agent."""
    th.set_num_threads(config.threads)
    agent = build_agent(config)
    agent.model.set_logger(configure(None, []))  # no output: the probe is the measurement
    probe = SoakProbe(agent, every)
    agent.model.learn(total_timesteps=config.steps, callback=probe, progress_bar=False)
    if not probe.rows or probe.rows[-1]["step"] != agent.model.num_timesteps:
        probe.sample()
    return probe.rows, agent


def verdicts(rows: list[dict[str, float]], agent: Agent, config: TrainConfig) -> list[str]:
    """One line per bound: graph <= K^d, index <= buffer episodes, RSS after the buffer fills."""
    feed = agent.feed
    assert feed is not None
    n_cells = feed.discretiser.n_cells
    episode_len = 200  # PointMaze training episodes (F.2); the bound below is for any length
    cap = config.buffer_size // episode_len + 2
    lines = [
        f"graph: max nodes {max(r['nodes'] for r in rows):.0f} <= K^d = {n_cells}: "
        f"{max(r['nodes'] for r in rows) <= n_cells}",
        f"episode index: max {max(r['index_episodes'] for r in rows):.0f} episodes, buffer "
        f"holds at most {cap} ({config.buffer_size} / {episode_len} + partial ones); index <= "
        f"buffer episodes at every sample: "
        f"{all(r['index_episodes'] <= r['buffer_episodes'] for r in rows)}",
    ]
    full = [r for r in rows if r["buffer_fill"] >= 1.0]
    if len(full) >= 2:
        first, last = full[0], full[-1]
        growth = last["rss_mb"] - first["rss_mb"]
        per_10k = growth / max(last["step"] - first["step"], 1) * 10_000
        lines.append(f"RSS after the buffer filled (step {first['step']:.0f} -> "
                     f"{last['step']:.0f}): {first['rss_mb']:.1f} -> {last['rss_mb']:.1f} MiB "
                     f"({growth:+.1f} MiB, {per_10k:+.2f} MiB per 10k steps); peak "
                     f"{max(r['hwm_mb'] for r in rows):.1f} MiB")
    else:
        lines.append("RSS: the buffer never filled twice between samples; run longer")
    return lines


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="PointMaze-U")
    parser.add_argument("--algo", default="gsrl", help="gsrl (the buffer probe needs its "
                        "related-experience buffer)")
    parser.add_argument("--steps", type=int, default=60_000)
    parser.add_argument("--buffer-size", type=int, default=5_000)
    parser.add_argument("--batch-size", type=int, default=32)
    parser.add_argument("--net-arch", default="64,64", help="comma-separated hidden layers")
    parser.add_argument("--gradient-steps", type=int, default=5)
    parser.add_argument("--learning-starts", type=int, default=1_000)
    parser.add_argument("--every", type=int, default=2_500, help="env steps between samples")
    parser.add_argument("--threads", type=int, default=1)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", dest="sets", action="append", default=[],
                        help="extra config key=value (repeatable)")
    parser.add_argument("--csv", type=Path, default=Path("soak.csv"))
    args = parser.parse_args()

    overrides: dict[str, Any] = {
        "env": args.env, "algo": args.algo, "steps": args.steps, "seed": args.seed,
        "buffer_size": args.buffer_size, "batch_size": args.batch_size,
        "net_arch": args.net_arch, "gradient_steps": args.gradient_steps,
        "learning_starts": args.learning_starts, "threads": args.threads,
        "progress_bar": False,
    }
    overrides.update(dict(s.split("=", 1) for s in args.sets))
    config = apply_overrides(TrainConfig(), overrides).validate()
    if config.steps < 10 * config.buffer_size:
        print(f"note: {config.steps} steps is less than 10x the buffer ({config.buffer_size})")

    rows, agent = run_soak(config, args.every)
    print("| " + " | ".join(COLUMNS) + " |\n|" + " ---: |" * len(COLUMNS))
    for r in rows:
        print("| " + " | ".join(f"{r[c]:g}" for c in COLUMNS) + " |")
    print()
    for line in verdicts(rows, agent, config):
        print(line)
    with args.csv.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=COLUMNS)
        writer.writeheader()
        writer.writerows(rows)
    print(f"\nwrote {args.csv}")


if __name__ == "__main__":
    main()
