"""Hand-computed checks of the K-bins discretiser (Sec. 4 "Impact of Discretization", F.3)."""

import numpy as np
import pytest

from gsrl.core.discretiser import UniformDiscretiser


@pytest.fixture
def maze() -> UniformDiscretiser:
    # The 15x15 point maze with K = 20: bins of width 0.75.
    return UniformDiscretiser(low=[0.0, 0.0], high=[15.0, 15.0], bins=20)


@pytest.mark.parametrize(
    ("x", "expected_bin"),
    [
        (0.0, 0),
        (0.74, 0),
        (0.75, 1),
        (1.5, 2),
        (7.5, 10),
        (14.999, 19),
        (15.0, 19),
        (-3.0, 0),
        (100.0, 19),
    ],
)
def test_bin_edges_and_clipping_1d(x: float, expected_bin: int) -> None:
    d = UniformDiscretiser(low=0.0, high=15.0, bins=20)
    assert d.cell_index([x]).tolist() == [expected_bin]
    assert d([x]) == expected_bin


def test_2d_ids_are_c_order(maze: UniformDiscretiser) -> None:
    # id = 20 * idx_x + idx_y (C order, last dimension fastest).
    assert maze([0.75, 14.999]) == 1 * 20 + 19  # 39
    assert maze([15.0, 0.0]) == 19 * 20 + 0  # 380
    assert maze([-3.0, 100.0]) == 0 * 20 + 19  # 19
    assert maze([7.5, 7.5]) == 10 * 20 + 10  # 210
    assert isinstance(maze([1.0, 1.0]), int)
    batch = maze(np.array([[0.75, 14.999], [15.0, 0.0], [-3.0, 100.0]]))
    assert batch.dtype == np.int64
    assert batch.tolist() == [39, 380, 19]
    assert maze.cell_index(np.array([[0.75, 14.999]])).tolist() == [[1, 19]]
    assert maze.n_cells == 400
    np.testing.assert_allclose(maze.bin_width, [0.75, 0.75])
    # ids agree with numpy's C-order flattening of the bin indices.
    idx = maze.cell_index(np.array([[3.3, 9.1], [12.0, 0.2]]))
    assert (
        maze(np.array([[3.3, 9.1], [12.0, 0.2]])).tolist()
        == np.ravel_multi_index(idx.T, (20, 20)).tolist()
    )


def test_cell_centre(maze: UniformDiscretiser) -> None:
    np.testing.assert_allclose(maze.cell_centre(39), [1.125, 14.625])
    centres = maze.cell_centre(np.array([[0, 399]]))
    assert centres.shape == (1, 2, 2)
    np.testing.assert_allclose(centres[0], [[0.375, 0.375], [14.625, 14.625]])
    # centre -> same cell
    ids = np.arange(400)
    assert maze(maze.cell_centre(ids)).tolist() == ids.tolist()
    with pytest.raises(ValueError, match="400"):
        maze.cell_centre(400)


def test_max_degree(maze: UniformDiscretiser) -> None:
    assert maze.max_degree(1.0) == 25  # ceil(1 / 0.75) = 2 -> 5 per axis
    assert maze.max_degree(0.75) == 9  # one bin edge per axis at most -> 3 per axis
    assert maze.max_degree(0.5) == 9
    assert maze.max_degree(2.0) == 49  # ceil(2.67) = 3 -> 7 per axis
    assert maze.max_degree([1.0, 0.5]) == 5 * 3
    assert UniformDiscretiser.exact_grid((5, 5)).max_degree(1.0) == 9  # 8 moves + stay
    assert UniformDiscretiser.exact_grid((2, 2)).max_degree(1.0) == 4  # capped at K per axis
    assert UniformDiscretiser([0, 0, 0], [1, 1, 1], 10).max_degree(0.1) == 27
    with pytest.raises(ValueError, match="max_step"):
        maze.max_degree(0.0)
    with pytest.raises(ValueError, match="max_step"):
        maze.max_degree([1.0, 1.0, 1.0])


def test_exact_grid_gives_exact_ids() -> None:
    w, h = 5, 3
    manual = UniformDiscretiser(low=[-0.5, -0.5], high=[w - 0.5, h - 0.5], bins=[w, h])
    grid = UniformDiscretiser.exact_grid((w, h))
    coords = np.array([(i, j) for i in range(w) for j in range(h)], dtype=np.float64)
    expected = [i * h + j for i in range(w) for j in range(h)]
    assert manual(coords).tolist() == expected
    assert grid(coords).tolist() == expected
    assert grid.n_cells == 15
    np.testing.assert_allclose(grid.cell_centre(np.array(expected)), coords)
    np.testing.assert_allclose(grid.bin_width, [1.0, 1.0])
    square = UniformDiscretiser.exact_grid(4)
    assert square.dim == 1 and square([3.0]) == 3


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"low": [0, 0], "high": [1, 1], "bins": 1}, "bins"),
        ({"low": [0, 0], "high": [1, 1], "bins": 2.5}, "bins"),
        ({"low": [0, 0], "high": [1, 1], "bins": [2, 3, 4]}, "bins"),
        ({"low": [0, 0], "high": [1, 1], "bins": True}, "bins"),
        ({"low": [0, 1], "high": [1, 1], "bins": 4}, "low < high"),
        ({"low": [0, np.nan], "high": [1, 1], "bins": 4}, "finite"),
        ({"low": [0, 0], "high": [1, np.inf], "bins": 4}, "finite"),
        ({"low": [0, 0], "high": [1, 1, 1], "bins": 4}, "shape"),
    ],
)
def test_validation(kwargs: dict, match: str) -> None:
    with pytest.raises(ValueError, match=match):
        UniformDiscretiser(**kwargs)


def test_bins_per_dimension_and_float_integral_bins() -> None:
    d = UniformDiscretiser([0, 0], [1, 2], bins=[2.0, 4])
    assert d.bins.tolist() == [2, 4]
    assert d([0.9, 1.9]) == 1 * 4 + 3


def test_call_validates_input(maze: UniformDiscretiser) -> None:
    with pytest.raises(ValueError, match="shape"):
        maze([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="non-finite"):
        maze([np.nan, 1.0])
