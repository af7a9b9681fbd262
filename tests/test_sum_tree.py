"""SumTree: exact prefix-sum queries against numpy's cumsum/searchsorted, sampling frequencies (chi-square)."""

import numpy as np
import pytest
from scipy import stats

from sb3_colregs.tesac.sum_tree import SumTree


def _tree(priorities: np.ndarray) -> SumTree:
    tree = SumTree(len(priorities))
    tree.update(np.arange(len(priorities)), priorities)
    return tree


@pytest.mark.parametrize("capacity", [1, 2, 7, 64, 100])
def test_prefix_sum_matches_searchsorted_exactly(capacity: int) -> None:
    rng = np.random.default_rng(capacity)
    # Integer priorities: every partial sum is exact in float64, so the oracle is exact too.
    p = rng.integers(0, 5, size=capacity).astype(float)
    p[rng.integers(capacity)] = 3.0  # at least one positive leaf
    tree = _tree(p)
    cumsum = np.cumsum(p)
    assert tree.total == cumsum[-1]
    values = np.concatenate([rng.uniform(0, cumsum[-1], 500), cumsum[cumsum < cumsum[-1]], [0.0]])
    expected = np.searchsorted(cumsum, values, side="right")
    np.testing.assert_array_equal(tree.find_prefix_sum(values), expected)
    assert np.all(p[tree.find_prefix_sum(values)] > 0)


def test_float_priorities_never_return_empty_leaves() -> None:
    rng = np.random.default_rng(1)
    p = rng.random(1000) * (rng.random(1000) < 0.3)  # ~70 % empty leaves
    tree = _tree(p)
    values = np.concatenate([rng.uniform(0, tree.total, 20_000), [np.nextafter(tree.total, 0.0)]])
    leaves = tree.find_prefix_sum(values)
    assert np.all(p[leaves] > 0)
    cumsum = np.cumsum(p)
    # Away from rounding boundaries the answer is the exact inverse CDF.
    clear = np.min(np.abs(values[:, None] - cumsum[None, p > 0]), axis=1) > 1e-9
    np.testing.assert_array_equal(leaves[clear], np.searchsorted(cumsum, values[clear], side="right"))


def test_update_total_min_count_and_duplicates() -> None:
    tree = SumTree(5)
    assert tree.total == 0.0 and tree.min == np.inf and tree.count == 0
    tree.update(np.array([0, 3, 3, 4]), np.array([2.0, 9.0, 1.5, 0.5]))  # index 3: last value wins
    np.testing.assert_array_equal(tree.priorities, [2.0, 0.0, 0.0, 1.5, 0.5])
    assert tree.total == 4.0 and tree.min == 0.5 and tree.count == 3
    tree.update(np.array([4]), 0.0)
    assert tree.total == 3.5 and tree.min == 1.5 and tree.count == 2
    np.testing.assert_array_equal(tree[np.array([0, 3])], [2.0, 1.5])
    with pytest.raises(ValueError, match="priorities"):
        tree.update(np.array([1]), np.array([-1.0]))
    with pytest.raises(IndexError):
        tree.update(np.array([5]), np.array([1.0]))
    with pytest.raises(ValueError, match="capacity"):
        SumTree(0)
    with pytest.raises(ValueError, match="empty"):
        SumTree(3).find_prefix_sum(np.array([0.1]))


@pytest.mark.parametrize("batch_size", [0, 32])
def test_sampling_frequencies_are_proportional(batch_size: int) -> None:
    """``batch_size`` 0: independent draws (inverse CDF of uniforms), else stratified batches."""
    rng = np.random.default_rng(7)
    p = rng.uniform(0.1, 3.0, size=40)
    p[[5, 17, 30]] = 0.0
    tree = _tree(p)
    if batch_size == 0:
        draws = tree.find_prefix_sum(rng.uniform(0.0, tree.total, 60_000))
    else:
        draws = np.concatenate([tree.sample(batch_size, rng) for _ in range(60_000 // batch_size)])
    counts = np.bincount(draws, minlength=len(p))
    assert counts[p == 0].sum() == 0
    expected = p[p > 0] / p.sum() * len(draws)  # brute-force proportional sampling
    assert stats.chisquare(counts[p > 0], expected).pvalue > 1e-3
    # Power check: the same counts clearly reject a distribution 10 % off on a few leaves.
    wrong = p[p > 0].copy()
    wrong[:5] *= 1.1
    assert stats.chisquare(counts[p > 0], wrong / wrong.sum() * len(draws)).pvalue < 1e-3


def test_stratified_sampling_covers_each_segment() -> None:
    p = np.ones(8)
    tree = _tree(p)
    # 8 equal leaves and 8 strata: every batch is a permutation-free sweep, one draw per leaf.
    for _ in range(20):
        np.testing.assert_array_equal(tree.sample(8, np.random.default_rng()), np.arange(8))
