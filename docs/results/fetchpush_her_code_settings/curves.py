"""Draw curves.png, write evaluations.csv and print the tables of this directory's README from the runs' progress.csv
(unfinished runs too, which `gsrl plot` leaves out).

    python docs/results/fetchpush_her_code_settings/curves.py [--out DIR] LABEL=RUNS_DIR [LABEL=RUNS_DIR ...]

``--out DIR``: write curves.png and evaluations.csv there (default: this script's directory).
``LABEL=FILE.csv`` in place of a runs directory draws the evaluation rows of an earlier
evaluations.csv (run directories are not committed), without a training curve.
"""

from __future__ import annotations

import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import pandas as pd  # noqa: E402

args = sys.argv[1:]
out = Path(__file__).parent
if args[:1] == ["--out"]:
    out, args = Path(args[1]), args[2:]
rows = []
fig, axes = plt.subplots(1, 2, figsize=(10, 3.6), sharex=True)


def evaluations(label, seed, steps, rates, **style):
    """Draw one seed's evaluation curve, keep its rows for evaluations.csv, print its table row."""
    line, = axes[0].plot(steps, rates, marker=".", label=f"{label} seed {seed}", **style)
    rows.extend({"recipe": label, "seed": seed, "step": int(step), "eval_success": rate}
                for step, rate in zip(steps, rates, strict=True))
    print(f"| {label} | {seed} | {int(max(steps, default=0))} | "
          + " ".join(f"{v:.1f}" for v in rates) + " |")
    return line


for arg in args:
    label, runs = arg.split("=", 1)
    if runs.endswith(".csv"):
        for seed, ev in pd.read_csv(runs).groupby("seed"):
            evaluations(label, seed, list(ev["step"]), list(ev["eval_success"]), ls="--")
        continue
    for run in sorted(Path(runs).glob("*__*__*")):
        seed = run.name.rsplit("__", 1)[1]
        df = pd.read_csv(run / "progress.csv")
        if "eval/success_rate" not in df:
            df["eval/success_rate"] = float("nan")   # no evaluation yet
        ev = df.dropna(subset=["eval/success_rate"])
        line = evaluations(label, seed, list(ev["time/total_timesteps"]),
                           list(ev["eval/success_rate"]))
        if "eval_policy/success_rate" in df:   # a run that plans at test time: the policy alone
            pe = df.dropna(subset=["eval_policy/success_rate"])
            evaluations(f"{label} (policy alone)", seed, list(pe["time/total_timesteps"]),
                        list(pe["eval_policy/success_rate"]), ls=":", color=line.get_color())
        # success on the real goal (GSRL's behaviour goal is often another one)
        key = "rollout/target_success" if "rollout/target_success" in df else "rollout/success_rate"
        tr = df.dropna(subset=[key])
        axes[1].plot(tr["time/total_timesteps"], tr[key].rolling(20).mean(),
                     color=line.get_color())
axes[0].set_title("evaluation success (10 episodes of 50 steps)")
axes[1].set_title("training success (real goal), rolling mean")
for ax in axes:
    ax.set_xlabel("env steps")
    ax.set_ylim(-0.02, 1.02)
    ax.grid(alpha=0.3)
axes[0].axhline(0.5, color="grey", ls="--", lw=0.8)
axes[0].legend(fontsize=7)
fig.tight_layout()
fig.savefig(out / "curves.png", dpi=110)
pd.DataFrame(rows).to_csv(out / "evaluations.csv", index=False)
