"""Learning-curve arithmetic on logged files (no agent code): steps to a success threshold,
final and best success. Used by ``summary.json`` and, later, sweep summaries."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

EVAL_KEY = "eval/success_rate"
STEP_KEY = "time/total_timesteps"


def read_eval_curve(progress_csv: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Evaluation rows of an SB3 ``progress.csv``: ``(env steps, success rate)``, sorted.

    :param progress_csv: path to the file
    :return: two float arrays of equal length (empty if no evaluation was logged)
    """
    steps: list[float] = []
    rates: list[float] = []
    with open(progress_csv, newline="") as fh:
        for row in csv.DictReader(fh):
            rate, step = row.get(EVAL_KEY, ""), row.get(STEP_KEY, "")
            if rate not in ("", None) and step not in ("", None):
                steps.append(float(step))
                rates.append(float(rate))
    order = np.argsort(steps, kind="stable")
    return np.asarray(steps)[order], np.asarray(rates)[order]


def steps_to_threshold(steps: np.ndarray, rates: np.ndarray, threshold: float) -> float:
    """First logged env step at which the success rate is ``>= threshold``; NaN if never.

    >>> steps_to_threshold(np.array([10, 20, 30]), np.array([0.1, 0.6, 0.4]), 0.5)
    20.0
    """
    hit = np.flatnonzero(np.asarray(rates) >= threshold)
    return float(steps[hit[0]]) if hit.size else math.nan


def curve_summary(steps: np.ndarray, rates: np.ndarray,
                  thresholds: tuple[float, ...] = (0.5, 0.8, 0.9)
                  ) -> dict[str, float | int | None]:
    """``steps_to_<thr>``, ``final_success``, ``best_success`` and ``evaluations``.

    NaN (threshold never reached, or no evaluation) is written as ``None`` so the result is
    valid JSON.
    """
    out: dict[str, float | None] = {}
    for thr in thresholds:
        out[f"steps_to_{thr:g}"] = steps_to_threshold(steps, rates, thr)
    out["final_success"] = float(rates[-1]) if len(rates) else math.nan
    out["best_success"] = float(np.max(rates)) if len(rates) else math.nan
    result: dict[str, float | int | None] = {
        k: (None if (v is not None and math.isnan(v)) else v) for k, v in out.items()}
    result["evaluations"] = len(rates)
    return result
