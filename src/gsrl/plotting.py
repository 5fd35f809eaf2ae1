"""Pictures drawn from logged files only (never from agent code)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt

from gsrl.summary import read_eval_curve


def plot_learning_curve(progress_csv: str | Path, out_png: str | Path, title: str = "") -> Path:
    """Evaluation success rate against env steps for one run.

    :param progress_csv: the run's ``progress.csv``
    :param out_png: where to write the PNG
    :param title: figure title (e.g. ``PointMaze-U / her / seed 0``)
    :return: the PNG path
    """
    steps, rates = read_eval_curve(progress_csv)
    fig, ax = plt.subplots(figsize=(6, 4), dpi=100)
    if len(steps):
        ax.plot(steps, rates, marker="o", ms=3, lw=1.5, color="tab:blue")
        ax.axhline(rates.max(), ls="--", lw=1, color="tab:blue", alpha=0.6,
                   label=f"best {rates.max():.2f}")
        ax.legend(loc="lower right")
    else:
        ax.text(0.5, 0.5, "no evaluation logged yet", ha="center", va="center",
                transform=ax.transAxes)
    ax.set_xlabel("env steps")
    ax.set_ylabel("evaluation success rate")
    ax.set_ylim(-0.03, 1.03)
    ax.grid(alpha=0.3)
    if title:
        ax.set_title(title)
    fig.tight_layout()
    out = Path(out_png)
    fig.savefig(out)
    plt.close(fig)
    return out
