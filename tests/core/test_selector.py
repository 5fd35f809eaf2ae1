"""Attention group selector (Eq. 2, 3, 5)."""

import numpy as np
import pytest
import torch

from gsrl.selector import AttentionScorer, GroupSelector

N, F = 3, 9


@pytest.fixture(autouse=True)
def _one_torch_thread():
    """Tiny nets: one intra-op thread avoids contention on the 2-core machine (DESIGN §4)."""
    before = torch.get_num_threads()
    torch.set_num_threads(1)
    yield
    torch.set_num_threads(before)


def _sample(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Group features where the correct group is the one with the largest feature 2."""
    x = rng.normal(size=(N, F))
    x[rng.integers(N), 2] += 2.0
    y = np.zeros(N, dtype=np.float32)
    y[np.argmax(x[:, 2])] = 1.0
    return x, y


def test_attention_shapes_and_formula() -> None:
    torch.manual_seed(0)
    net = AttentionScorer(F, embed_dim=8, hidden=16)
    x = torch.randn(N, F)
    att = net.attention(x)
    assert att.shape == (N, 8)
    f = net.embed(x)
    expected = torch.softmax(f @ f.T / np.sqrt(N), dim=-1) @ f  # Eq. (2), Q = K = V = F
    torch.testing.assert_close(att, expected)
    assert net(x).shape == (N,)
    assert net.attention(torch.randn(5, N, F)).shape == (5, N, 8)
    assert net(torch.randn(5, N, F)).shape == (5, N)


def test_padding_mask_matches_unpadded() -> None:
    torch.manual_seed(0)
    net = AttentionScorer(F)
    x = torch.randn(2, F)
    padded = torch.cat([x, torch.randn(3, F)]).unsqueeze(0)
    mask = torch.tensor([[True, True, False, False, False]])
    torch.testing.assert_close(net(padded, mask)[0, :2], net(x))


def test_scores_are_permutation_equivariant() -> None:
    sel = GroupSelector(F, seed=0)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(5, F))
    s = sel.scores(x)
    assert s.shape == (5,) and ((s > 0) & (s < 1)).all()
    perm = np.array([3, 0, 4, 1, 2])
    np.testing.assert_allclose(sel.scores(x[perm]), s[perm], rtol=1e-5, atol=1e-6)


def test_epsilon_schedule_is_linear_in_labels() -> None:
    sel = GroupSelector(F, eps_start=1.0, eps_end=0.05, eps_decay_labels=50, seed=0)
    rng = np.random.default_rng(0)
    assert sel.epsilon == pytest.approx(1.0)
    for k in range(1, 61):
        sel.add_label(*_sample(rng))
        if k == 25:
            assert sel.epsilon == pytest.approx(1.0 - 0.95 * 0.5)
        if k == 50:
            assert sel.epsilon == pytest.approx(0.05)
    assert sel.epsilon == pytest.approx(0.05)
    assert GroupSelector(F, eps_decay_labels=0).epsilon == pytest.approx(0.05)


def test_select_explores_then_exploits() -> None:
    rng = np.random.default_rng(0)
    x = rng.normal(size=(4, F))
    explorer = GroupSelector(F, seed=1)  # eps = 1 with no labels: uniform over groups
    picks = [explorer.select(x) for _ in range(400)]
    counts = np.bincount(picks, minlength=4)
    assert (counts > 60).all()
    greedy = GroupSelector(F, eps_start=0.0, eps_end=0.0, seed=1)
    assert {greedy.select(x) for _ in range(20)} == {int(np.argmax(greedy.scores(x)))}


def test_seed_makes_it_deterministic_without_touching_global_rng() -> None:
    torch.manual_seed(123)
    before = torch.rand(1)
    torch.manual_seed(123)
    a = GroupSelector(F, seed=7)
    after = torch.rand(1)
    assert torch.equal(before, after)  # init under fork_rng
    b = GroupSelector(F, seed=7)
    x = np.random.default_rng(0).normal(size=(N, F))
    np.testing.assert_array_equal(a.scores(x), b.scores(x))


def test_loss_falls_and_hit_rate_rises() -> None:
    """Online, as in GSRL: one hindsight label and one Adam step per episode, 300 episodes."""
    rng = np.random.default_rng(100)
    sel = GroupSelector(F, seed=0)
    test = [_sample(rng) for _ in range(300)]

    def hit_rate() -> float:
        return float(np.mean([np.argmax(sel.scores(x)) == np.argmax(y) for x, y in test]))

    start = hit_rate()
    losses = []
    for _ in range(300):
        x, y = _sample(rng)
        chosen = sel.select(x)
        sel.add_label(x, y, selected=chosen)
        losses.append(sel.train_step())
    end = hit_rate()
    assert start < 0.6  # ~1/N at initialisation
    assert end > 0.9
    assert np.mean(losses[-30:]) < 0.6 * np.mean(losses[:30])
    assert 0.0 <= sel.hit_rate <= 1.0 and sel.n_labels == 300 and sel.n_stored == 256


def test_variable_group_counts_and_validation() -> None:
    sel = GroupSelector(F, seed=0, batch_size=8)
    rng = np.random.default_rng(0)
    assert np.isnan(sel.train_step())  # empty buffer
    for n in (2, 3, 4, 1):
        y = np.zeros(n)
        y[0] = 1
        sel.add_label(rng.normal(size=(n, F)), y)
    assert np.isfinite(sel.train_step(3))
    assert sel.scores(rng.normal(size=(6, F))).shape == (6,)
    with pytest.raises(ValueError, match="features"):
        sel.scores(rng.normal(size=(3, F + 1)))
    with pytest.raises(ValueError, match="label"):
        sel.add_label(rng.normal(size=(3, F)), np.zeros(2))


def test_state_dict_round_trip() -> None:
    rng = np.random.default_rng(0)
    a = GroupSelector(F, seed=0)
    for _ in range(40):
        a.add_label(*_sample(rng), selected=0)
    a.train_step(5)
    state = a.state_dict()
    b = GroupSelector(F, seed=99)
    b.load_state_dict(state)
    x = rng.normal(size=(N, F))
    np.testing.assert_array_equal(a.scores(x), b.scores(x))
    assert (b.n_labels, b.n_stored, b.epsilon, b.hit_rate) == (
        a.n_labels,
        a.n_stored,
        a.epsilon,
        a.hit_rate,
    )
    assert [a.select(x) for _ in range(20)] == [b.select(x) for _ in range(20)]
    assert a.train_step(2) == pytest.approx(b.train_step(2))
