"""The paper's experiments as data: ``gsrl reproduce NAME`` runs one of :data:`REPRODUCE`.

Each preset is a sweep (envs x algorithm labels x seeds) with its own overrides. The default
budgets are sized so a preset finishes in one sitting on a 2-core machine with 2 local workers
(one torch thread each), from the rates measured there: on PointMaze-U with an evaluation
every 2500 steps, a run of the default GSRL cost 13-23 ms per env step and one of the paper's
12 ms (docs/results/paper_group_division_5seeds; the 10 evaluation episodes of 500 steps, twice
for a planning run, are much of it), so a 20k-step run takes 4-7 min, two at a time, which
gives the times in each preset's ``budget`` line; ``--full`` uses
:attr:`ReproducePreset.full_steps`, 10 seeds and 100 evaluation episodes per point (App. F.2:
"estimated by 10^2 samples"). The paper does not state the x-axis budgets of Fig. 6 in its
text; the full budgets are ours (100k env steps on the U-maze, more for the larger mazes, 1M on
the MuJoCo tasks, which need the ``mujoco`` extra).

Variants are algorithm labels with per-label overrides (``gsrl[NEIGH3]`` with
``gsrl.variant=NEIGH3``), the same general mechanism as ``gsrl compare --set-algo``.
``gsrl`` is the default GSRL (the paper's algorithm plus the mechanisms beyond the paper that
``gsrl config`` lists) and ``gsrl[paper]`` the paper's algorithm; the figure presets comparing
methods run both. The paper's ablation presets (fig6g, table1, fig6h, related) run each
setting both ways: ``gsrl[paper+NEIGH3]`` varies the paper's algorithm, as the paper's panels
do, and ``gsrl[NEIGH3]`` the default GSRL; ``ablation`` removes one mechanism beyond the paper
at a time.
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class ReproducePreset:
    """One of the paper's experiments as a sweep.

    :param name: preset name (``gsrl reproduce NAME``)
    :param what: the figure or table it reproduces
    :param envs: environment ids
    :param algos: algorithm labels
    :param algo_sets: ``ALGO:key=value`` overrides (variants)
    :param sets: overrides for every run
    :param steps: default env steps per run
    :param seeds: default number of seeds
    :param full_steps: ``--full`` env steps per run
    :param full_seeds: ``--full`` seeds
    :param full_sets: extra overrides with ``--full``
    :param budget: what the default costs on the 2-core machine
    :param full_budget: what ``--full`` costs there (empty: not stated)
    :param out: default sweep directory name (presets sharing runs share it)
    :param focus: which table answers the question (shown after the run)
    """

    name: str
    what: str
    envs: tuple[str, ...]
    algos: tuple[str, ...]
    algo_sets: tuple[str, ...] = ()
    sets: tuple[str, ...] = ()
    steps: int | None = 30_000
    seeds: int = 3
    full_steps: int | None = 100_000
    full_seeds: int = 10
    full_sets: tuple[str, ...] = ("eval_episodes=100",)
    budget: str = ""
    full_budget: str = ""
    out: str = ""
    focus: str = "summary"
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def out_name(self) -> str:
        """Default sweep directory name (under ``runs/reproduce/``)."""
        return self.out or self.name


_EVAL = ("eval_freq=2500",)  # 12 points on a 30k curve (the config default is 5000)
_BASELINES = ("gsrl", "her", "cher", "goalgan", "map")  # Fig. 6's methods
_ROBOT_FULL = ("eval_episodes=100",)


def _robotic(name: str, what: str, env: str, budget: str, full_budget: str,
             note: str) -> ReproducePreset:
    """A Fig. 6 panel on a MuJoCo task: the five methods on the env's recipe (its settings,
    step budget and evaluation frequency: ``gsrl envs ENV``); ``--full``: 10 seeds and 100
    evaluation episodes per point. ``--set recipe=paper`` runs the paper's F.3 settings."""
    return ReproducePreset(
        name=name, what=what, envs=(env,), algos=_BASELINES, steps=None, seeds=2,
        full_steps=None, full_sets=_ROBOT_FULL, budget=budget, full_budget=full_budget,
        notes=(note,))


# FetchPush's recipe: 500k steps; sweeps measured 8.6 and 17 ms per env step with two runs side
# by side on two 2-core machines (docs/results/fetchpush_default_command_2seeds,
# docs/results/fetchpush_gsrl_vs_her_500k): 1.2-2.4 h per pair of runs
_FETCH_BUDGET = ("5 algos x 2 seeds x the recipe's 500k steps = 5M env steps: about 6-12 h with "
                 "2 workers (8.6-17 ms per env step measured, two runs side by side)")
_FETCH_FULL = "5 algos x 10 seeds x 500k steps: about 1.25-2.5 days with 2 workers"
_FETCH_NOTE = ("the recipe learns FetchPush: HER reached 0.5 at 250k / 475k, GSRL's policy alone "
               "at 150k / 175k (2 of 2 seeds, docs/results/fetchpush_default_command_2seeds); "
               "--set recipe=paper: the paper's settings, under which HER stays at chance for "
               "500k")
_FETCH_OBSTACLE_NOTE = ("its own recipe (FetchPush's with 100-step episodes: the way around the "
                        "wall takes 43-71 steps) is not measured to learn: HER and GSRL stayed "
                        "at 0.0 for its 500k steps (seed 0 each; GSRL pushed the cube past the "
                        "wall's end in 377 episodes, HER in 12; docs/results/fetchpush_obstacle)")
# AntMaze's recipe: 1M steps of one update each; 45-72 env steps/s per run measured with two to
# four runs on 2 cores (docs/results/antmaze_anchor_schedule)
_ANT_BUDGET = ("5 algos x 2 seeds x the recipe's 1M steps = 10M env steps: about 20-30 h with 2 "
               "workers (45-72 env steps/s per run measured); checkpointed every 50k, so "
               "re-running the command resumes it")
_ANT_FULL = "5 algos x 10 seeds x 1M steps: about 4-6.5 days with 2 workers"
_ANT_NOTE = ("no recipe is known yet under which a method learns AntMaze here (every "
             "evaluation 0.0): on the recipe HER's ant walked up to 2.4 units per episode by "
             "275k steps, the way is about 24 (docs/results/antmaze_anchor_schedule); under "
             "the paper's settings nothing moved at 70k (docs/results/antmaze_ufar_partial)")

HARD_BUDGET = ("6 algos x 2 envs x 3 seeds x 50k steps = 1.8M env steps: about 2-2.5 h "
               "(measured rates in docs/results/hard_mazes_frontier_vs_her_5seeds)")

_GROUPS = ("NOGroup", "UNCERT2", "UNCERT3", "UNCERT4", "NEIGH3")
_GROUP_BUDGET = ("5 group divisions x 2 methods x 5 seeds x 20k steps = 1M env steps: about "
                 "2 h (measured: docs/results/paper_group_division_5seeds)")
_DISCRETE = ("DISCRETE10", "DISCRETE20", "DISCRETE30")
_RELATED = ("ALL", "RELATED")


def _variants(names: tuple[str, ...]) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Labels and ``LABEL:key=value`` overrides of one of the paper's ablations, both ways: on
    the default GSRL (``gsrl[NAME]``), then on the paper's algorithm (``gsrl[paper+NAME]``),
    each label naming its ``gsrl.method`` and ``gsrl.variant``."""
    rows = [(f"gsrl[{n}]", "default", n) for n in names]
    rows += [(f"gsrl[paper+{n}]", "paper", n) for n in names]
    labels = tuple(label for label, _, _ in rows)
    return labels, tuple(f"{label}:{kv}" for label, method, n in rows
                         for kv in (f"gsrl.method={method}", f"gsrl.variant={n}"))


# the default method's ablation: one mechanism beyond the paper removed at a time (test-time
# planning needs no runs of its own: every planning run also logs its policy alone)
_MECHANISMS: dict[str, tuple[str, ...]] = {
    "waypoints": ("gsrl.waypoint_hops=0", "gsrl.eval_waypoints=false"),
    "target": ("gsrl.target_share=0",),
    "give_up": ("gsrl.give_up=0",),
    "uniform_replay": ("gsrl.related_fraction=1",),
    "go_explore": ("gsrl.go_explore=0",),
    "boundary_s_last": ("gsrl.last_candidate=always",),
    "good_turing": ("gsrl.certainty=degree",),
}
_DEEP_ABLATION: dict[str, tuple[str, ...]] = {
    "deep-depth": ("gsrl.depth=0",),
    **{f"deep-{name}": sets for name, sets in _MECHANISMS.items()}}


def _ablation(base: str, method: str, rows: dict[str, tuple[str, ...]]
              ) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """Labels and ``LABEL:key=value`` overrides of an ablation: the base label, then one label
    per row, each naming its ``gsrl.method`` explicitly."""
    labels = (base, *(f"gsrl[{tag}]" for tag in rows))
    sets = tuple(f"gsrl[{tag}]:{kv}" for tag, row in rows.items()
                 for kv in (f"gsrl.method={method}", *row))
    return labels, sets


_ABLATION_LABELS, _ABLATION_SETS = _ablation("gsrl", "default", _DEEP_ABLATION)

_GROUP_LABELS, _GROUP_SETS = _variants(_GROUPS)
_DISCRETE_LABELS, _DISCRETE_SETS = _variants(_DISCRETE)
_RELATED_LABELS, _RELATED_SETS = _variants(_RELATED)

REPRODUCE: dict[str, ReproducePreset] = {p.name: p for p in (
    ReproducePreset(
        name="fig6a", what="Fig. 6(a): Maze (PointMaze-U), GSRL vs the baselines",
        envs=("PointMaze-U",), algos=(*_BASELINES, "gsrl[paper]"), sets=_EVAL,
        steps=20_000, seeds=5,
        budget="6 algos x 5 seeds x 20k steps = 600k env steps: about 70 min (measured: "
               "docs/results/paper_baselines_umaze_5seeds)"),
    _robotic("fig6b", "Fig. 6(b): AntMaze (AntMaze-U), GSRL vs the baselines", "AntMaze-U",
             _ANT_BUDGET, _ANT_FULL, _ANT_NOTE),
    _robotic("fig6c", "Fig. 6(c): FetchPush, GSRL vs the baselines", "FetchPush",
             _FETCH_BUDGET, _FETCH_FULL, _FETCH_NOTE),
    _robotic("fig6d", "Fig. 6(d): FetchPush with obstacle, GSRL vs the baselines",
             "FetchPush-Obstacle", _FETCH_BUDGET, _FETCH_FULL, _FETCH_OBSTACLE_NOTE),
    ReproducePreset(
        name="fig6e", what="Fig. 6(e): maze sizes SMALL / MEDIUM / LARGE, GSRL vs HER",
        envs=("PointMaze-S", "PointMaze-M", "PointMaze-L"), algos=("gsrl", "gsrl[paper]", "her"),
        sets=_EVAL, steps=30_000, seeds=3, full_steps=200_000,
        budget="3 envs x 3 algos x 3 seeds x 30k steps = 810k env steps: about 1.5-2.5 h"),
    _robotic("fig6f", "Fig. 6(f): AntMaze with obstacle (AntMaze-U-Obstacle), GSRL vs the "
             "baselines", "AntMaze-U-Obstacle", _ANT_BUDGET, _ANT_FULL, _ANT_NOTE),
    ReproducePreset(
        name="fig6g", what="Fig. 6(g): group division NOGroup, UNCERT2/3/4, NEIGH3",
        envs=("PointMaze-U",), algos=_GROUP_LABELS, algo_sets=_GROUP_SETS, sets=_EVAL,
        steps=20_000, seeds=5, focus="asymptote",
        budget=_GROUP_BUDGET),
    ReproducePreset(
        name="table1", what="Table 1: asymptotic success of the group divisions (the fig6g "
                            "runs; the asymptote column)",
        envs=("PointMaze-U",), algos=_GROUP_LABELS, algo_sets=_GROUP_SETS, sets=_EVAL,
        steps=20_000, seeds=5, out="fig6g", focus="asymptote",
        budget="the fig6g sweep (shared directory: runs done once serve both)"),
    ReproducePreset(
        name="fig6h", what="Fig. 6(h): discretisation K = 10, 20, 30",
        envs=("PointMaze-U",), algos=_DISCRETE_LABELS, algo_sets=_DISCRETE_SETS, sets=_EVAL,
        steps=20_000, seeds=3,
        budget="3 settings x 2 methods x 3 seeds x 20k steps = 360k env steps: about 40 min "
               "(measured: docs/results/paper_discretisation_3seeds)"),
    ReproducePreset(
        name="related", what="Related experience (Eq. 7): ALL (uniform replay) vs RELATED",
        envs=("PointMaze-U",), algos=_RELATED_LABELS, algo_sets=_RELATED_SETS, sets=_EVAL,
        steps=20_000, seeds=3,
        budget="2 settings x 2 methods x 3 seeds x 20k steps = 240k env steps: about 25-40 min"),
    ReproducePreset(
        name="hard", what="Hard exploration: far-goal S and M mazes, where HER alone does "
                          "not find the target; the default GSRL, the paper's GSRL, HER and "
                          "the baselines",
        envs=("PointMaze-S-Far", "PointMaze-M-Far"),
        algos=("gsrl", "gsrl[paper]", "her", "mega", "map", "cher"),
        sets=("eval_freq=5000",), steps=50_000, seeds=3, full_steps=100_000, full_seeds=5,
        budget=HARD_BUDGET,
        notes=("HER reaches 0.0 at every evaluation of 100k steps on PointMaze-S-Far (seeds 0 "
               "and 1); the README's table: docs/results/deep_route_pointmazes_5seeds",)),
    ReproducePreset(
        name="ablation", what="Ablation on PointMaze-M-Far: the default gsrl and, one at a "
                              "time, each of its mechanisms beyond the paper removed",
        envs=("PointMaze-M-Far",), algos=_ABLATION_LABELS, algo_sets=_ABLATION_SETS,
        sets=("eval_freq=5000",), steps=50_000, seeds=3, full_steps=100_000, full_seeds=5,
        budget="9 variants x 3 seeds x 50k steps = 1.35M env steps: about 1.3 h (27 runs "
               "took 4-6 min each, two at a time; docs/results/ablation_deep_route_mfar)"),
    ReproducePreset(
        name="f5", what="App. F.5: exploration, graph nodes and edges at episodes 10/50/100, "
                        "the default and the paper's GSRL vs HER (its passive graph)",
        envs=("PointMaze-U",), algos=("gsrl", "gsrl[paper]", "her"),
        sets=("eval_freq=5000", "map_episodes=10,50,100"), steps=20_000, seeds=5,
        full_steps=20_000, focus="exploration",
        budget="3 algos x 5 seeds x 100 episodes (20k steps) = 300k env steps: about 25-45 min",
        notes=("100 training episodes of 200 steps are 20k env steps; the snapshot of "
               "episode 100 is taken at the run's last step",)),
)}
"""Every ``gsrl reproduce`` preset by name."""
