"""Per-seed evaluation curves of this folder's evaluations.csv -> curves.png."""

import csv
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

here = Path(__file__).parent
rows = list(csv.DictReader((here / "evaluations.csv").open()))
fig, ax = plt.subplots(figsize=(7, 4))
styles = {("her", "eval_success"): ("HER", "tab:orange", "-"),
          ("gsrl", "eval_success"): ("GSRL, planning", "tab:blue", "-"),
          ("gsrl", "eval_policy_success"): ("GSRL, policy alone", "tab:blue", "--")}
for (algo, key), (label, colour, line) in styles.items():
    for seed in ("0", "1"):
        pts = [(int(r["steps"]), float(r[key])) for r in rows
               if r["algo"] == algo and r["seed"] == seed and r[key]]
        x, y = zip(*pts, strict=True)
        ax.plot(x, y, line, color=colour, alpha=0.6 + 0.4 * (seed == "0"),
                label=f"{label}, seed {seed}")
ax.axhline(0.5, color="grey", lw=0.5)
ax.set_xlabel("env steps")
ax.set_ylabel("evaluation success (10 episodes)")
ax.set_title("FetchPush, `gsrl train --env FetchPush` (the fetch recipe), 2 seeds")
ax.legend(fontsize=7, ncol=2)
fig.tight_layout()
fig.savefig(here / "curves.png", dpi=110)
