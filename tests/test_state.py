"""Pickle-free snapshots (gsrl.state) and checkpoint files (gsrl.sb3.checkpoint)."""

from __future__ import annotations

import json
from collections import deque
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest
import torch as th

from gsrl import state
from gsrl.core.graph import TransitionGraph
from gsrl.sb3.checkpoint import (
    CheckpointError,
    find_checkpoint,
    list_checkpoints,
    load_checkpoint,
    write_checkpoint,
)
from gsrl.selector import GroupSelector


@dataclass
class Snap:
    cells: np.ndarray
    groups: list[np.ndarray]


class Holder:
    def __init__(self) -> None:
        self.shared = Snap(np.arange(3), [np.array([1, 2])])
        self.again = self.shared
        self.table = {3: {4, 5}, 7: set()}
        self.window: deque[float] = deque([1.0, 2.0], maxlen=3)
        self.pair = (1, "a")
        self.rng = np.random.default_rng(0)
        self.scalar = np.float32(2.5)
        self.fn = lambda: 1   # wiring: skipped
        self.net = th.nn.Linear(2, 1)
        self.gen = th.Generator().manual_seed(3)


def test_round_trip_restores_values_types_and_shared_references() -> None:
    h = Holder()
    tree, arrays, tensors = state.capture(h)
    json.dumps(tree)   # the tree is plain JSON
    # change everything, then restore into the changed object
    h.shared.cells[:] = -1
    h.table[3].add(99)
    h.window.append(9.0)
    expected_draw = np.random.default_rng(0).random()
    h.rng.random()
    with th.no_grad():
        h.net.weight.fill_(7.0)
    saved_weight = tensors["root.net"]["weight"].clone()
    h.gen.manual_seed(11)
    fn = h.fn
    out = state.restore(tree, arrays, tensors, into=h)
    assert out is h
    np.testing.assert_array_equal(h.shared.cells, [0, 1, 2])
    assert h.again is h.shared                        # the reference is shared again
    assert h.table == {3: {4, 5}, 7: set()}
    assert isinstance(h.window, deque) and list(h.window) == [1.0, 2.0] and h.window.maxlen == 3
    assert h.pair == (1, "a")
    assert h.rng.random() == expected_draw
    assert isinstance(h.scalar, np.float32) and h.scalar == 2.5
    assert h.fn is fn                                  # wiring untouched
    assert th.equal(h.net.weight, saved_weight)
    assert th.equal(h.gen.get_state(), th.Generator().manual_seed(3).get_state())


def test_capture_is_a_copy() -> None:
    h = Holder()
    _tree, arrays, tensors = state.capture(h)
    h.shared.cells[0] = 42
    with th.no_grad():
        h.net.weight.add_(1.0)
    assert arrays["root.shared.cells"][0] == 0
    assert not th.equal(tensors["root.net"]["weight"], h.net.weight)


def test_refuses_foreign_objects_and_classes() -> None:
    class Foreign:
        pass

    box = Holder()
    box.other = Foreign()  # type: ignore[attr-defined]
    with pytest.raises(state.StateError, match=r"root\.other: cannot snapshot"):
        state.capture(box)
    evil = {"__obj__": "os:system", "attrs": {}}
    with pytest.raises(state.StateError, match="os:system"):
        state.restore(evil, {}, {})


# the snapshot only takes objects of gsrl's own classes: these two pose as such
Snap.__module__ = Holder.__module__ = "gsrl.tests_helper"


def test_graph_and_selector_round_trip_behave_the_same() -> None:
    g = TransitionGraph("continuous", max_degree=3)
    for u, v in [(0, 1), (1, 2), (2, 1), (1, 0), (0, 2)]:
        g.add_transition(u, v, obs_next=np.array([v, v], float), ag_next=np.array([v], float))
    sel = GroupSelector(4, seed=0)
    rng = np.random.default_rng(1)
    for i in range(10):
        lab = np.zeros(3)
        lab[i % 3] = 1
        sel.add_label(rng.normal(size=(3, 4)), lab, selected=0)
    tree, arrays, tensors = state.capture({"graph": g, "selector": sel})
    later = [sel.train_step(2) for _ in range(3)]
    g.add_transition(2, 3)
    fresh_g = TransitionGraph("continuous", max_degree=3)
    fresh_sel = GroupSelector(4, seed=9)
    state.restore(tree, arrays, tensors, into={"graph": fresh_g, "selector": fresh_sel})
    assert [fresh_sel.train_step(2) for _ in range(3)] == later
    np.testing.assert_array_equal(fresh_g.nodes(), [0, 1, 2])
    assert fresh_g.n_edges == 5
    np.testing.assert_array_equal(fresh_g.boundary_array(), g.boundary_array()[:-1]
                                  if 3 in g.boundary_array() else g.boundary_array())


def _write(run: Path, step: int, algo: str = "gsrl") -> Path:
    return write_checkpoint(run, step, {"env": "PointMaze-U", "algo": algo}, {"step": step},
                            {"a": np.arange(step)}, {"t": th.ones(2) * step}, keep=3)


def test_checkpoint_files_are_verified_and_torn_ones_skipped(tmp_path: Path) -> None:
    for step in (100, 200, 300):
        _write(tmp_path, step)
    ckpt = find_checkpoint(tmp_path)
    assert ckpt.step == 300 and ckpt.state == {"step": 300}
    np.testing.assert_array_equal(ckpt.arrays["a"], np.arange(300))
    assert th.equal(ckpt.tensors["t"], th.ones(2) * 300)
    ckpt.close()
    # a torn newest checkpoint (file cut short) and a write that never finished
    newest = list_checkpoints(tmp_path)[-1]
    data = (newest / "arrays.npz").read_bytes()
    (newest / "arrays.npz").write_bytes(data[: len(data) // 2])
    (tmp_path / "checkpoints" / "step_0000000400.tmp").mkdir()
    with pytest.warns(UserWarning, match="does not match the manifest"):
        ckpt = find_checkpoint(tmp_path)
    assert ckpt.step == 200
    ckpt.close()
    # no manifest: the write did not finish
    (list_checkpoints(tmp_path)[1] / "manifest.json").unlink()
    with pytest.raises(CheckpointError, match="no manifest"):
        load_checkpoint(list_checkpoints(tmp_path)[1])


def test_keep_deletes_old_checkpoints_and_other_runs_are_refused(tmp_path: Path) -> None:
    for step in (1, 2, 3, 4):
        write_checkpoint(tmp_path, step, {"algo": "her"}, {}, {}, {}, keep=2)
    assert [p.name for p in list_checkpoints(tmp_path)] == ["step_0000000003", "step_0000000004"]
    with pytest.raises(CheckpointError, match=r"algo='her'.*algo='gsrl'"):
        find_checkpoint(tmp_path, expect={"algo": "gsrl"})
    with pytest.raises(CheckpointError, match="no checkpoint"):
        find_checkpoint(tmp_path / "elsewhere")


def test_checkpoint_needs_no_pickle(tmp_path: Path) -> None:
    path = _write(tmp_path, 5)
    np.load(path / "arrays.npz", allow_pickle=False)["a"]
    th.load(path / "torch.pt", weights_only=True)
    json.loads((path / "state.json").read_text())
