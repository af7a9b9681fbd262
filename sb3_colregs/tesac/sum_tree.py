"""Array sum-tree (with a min-tree twin) for proportional prioritized replay.

Schaul, Quan, Antonoglou and Silver, "Prioritized Experience Replay", ICLR 2016, Appendix B.2.1: a binary
segment tree whose leaves hold the priorities and whose inner nodes hold the sums of their children, so that
the total is O(1), and both an update and a prefix-sum query are O(log n). Everything here works on whole
batches at once (one numpy operation per tree level), which is what the replay buffer needs: a batch of
``batch_size`` queries per gradient step and a batch of ``n_envs`` insertions per environment step.

The min-tree gives the smallest positive priority in O(1); the importance-sampling weights are normalised by
it (``max_i w_i`` is attained at the smallest priority). Leaves with priority 0 are "empty": they are never
sampled and do not count for the minimum.
"""

from __future__ import annotations

import numpy as np


class SumTree:
    """Sum-tree and min-tree over ``capacity`` non-negative priorities, all zero at construction.

    Node 1 is the root, node ``i`` has children ``2i`` and ``2i + 1`` and the leaves are nodes
    ``size .. size + capacity - 1`` where ``size`` is the smallest power of two ``>= capacity``.

    :param capacity: number of leaves (>= 1).
    """

    def __init__(self, capacity: int) -> None:
        if int(capacity) != capacity or capacity < 1:
            raise ValueError(f"capacity must be an integer >= 1, got {capacity!r}")
        self.capacity = int(capacity)
        self._size = 1
        while self._size < self.capacity:
            self._size *= 2
        self._depth = self._size.bit_length() - 1
        self._sum = np.zeros(2 * self._size, dtype=np.float64)
        self._min = np.full(2 * self._size, np.inf, dtype=np.float64)
        self._count = 0

    @property
    def count(self) -> int:
        """:return: the number of leaves with a positive priority."""
        return self._count

    @property
    def total(self) -> float:
        """:return: the sum of all priorities."""
        return float(self._sum[1])

    @property
    def min(self) -> float:
        """:return: the smallest positive priority (``inf`` when every leaf is 0)."""
        return float(self._min[1])

    @property
    def priorities(self) -> np.ndarray:
        """:return: a read-only view of the leaf priorities, shape (capacity,)."""
        view = self._sum[self._size : self._size + self.capacity]
        view.flags.writeable = False
        return view

    def __getitem__(self, indices: np.ndarray | int) -> np.ndarray:
        """:return: the priorities of the given leaves."""
        return self._sum[self._size + self._check(np.asarray(indices, dtype=np.int64))]

    def _check(self, indices: np.ndarray) -> np.ndarray:
        if indices.size and (indices.min() < 0 or indices.max() >= self.capacity):
            raise IndexError(f"leaf index out of range [0, {self.capacity})")
        return indices

    def update(self, indices: np.ndarray, priorities: np.ndarray | float) -> None:
        """Set the priorities of a batch of leaves and refresh their ancestors.

        With repeated indices the last occurrence wins (as for sequential updates).

        :param indices: leaf indices, shape (B,).
        :param priorities: non-negative finite priorities, shape (B,) or a scalar.
        """
        indices = self._check(np.asarray(indices, dtype=np.int64).reshape(-1))
        priorities = np.broadcast_to(np.asarray(priorities, dtype=np.float64), indices.shape)
        if indices.size == 0:
            return
        if not np.all(np.isfinite(priorities)) or priorities.min() < 0.0:
            raise ValueError("priorities must be finite and >= 0")
        # Keep the last occurrence of each index: numpy does not define which duplicate a fancy assignment keeps.
        rev_unique, rev_first = np.unique(indices[::-1], return_index=True)
        values = priorities[::-1][rev_first]
        nodes = rev_unique + self._size
        self._count += int(np.count_nonzero(values > 0.0)) - int(np.count_nonzero(self._sum[nodes] > 0.0))
        self._sum[nodes] = values
        self._min[nodes] = np.where(values > 0.0, values, np.inf)
        for _ in range(self._depth):
            nodes = nodes // 2
            # ``nodes`` stays sorted, so dropping repeats only needs a neighbour comparison.
            nodes = nodes[np.concatenate(([True], nodes[1:] != nodes[:-1]))]
            left = 2 * nodes
            self._sum[nodes] = self._sum[left] + self._sum[left + 1]
            self._min[nodes] = np.minimum(self._min[left], self._min[left + 1])

    def find_prefix_sum(self, values: np.ndarray) -> np.ndarray:
        """Inverse of the cumulative sum: for each ``v`` the smallest leaf ``i`` with ``p_0 + ... + p_i > v``.

        This is ``np.searchsorted(np.cumsum(p), v, side="right")`` in O(B log n), and it never returns a leaf
        of priority 0. Values outside [0, total) are clipped into it.

        :param values: query values, shape (B,).
        :return: leaf indices, shape (B,), int64.
        """
        total = self._sum[1]
        if not total > 0.0:
            raise ValueError("cannot query an empty sum-tree (total priority is 0)")
        v = np.clip(np.asarray(values, dtype=np.float64).reshape(-1), 0.0, np.nextafter(total, 0.0))
        nodes = np.ones(v.shape, dtype=np.int64)
        for _ in range(self._depth):
            left = 2 * nodes
            left_sum = self._sum[left]
            go_right = v >= left_sum
            v = np.where(go_right, v - left_sum, v)
            nodes = left + go_right
        leaves = nodes - self._size
        # Rounding in the inner sums can push a query just past the last positive leaf of a subtree onto an
        # empty (zero) leaf; those rare queries are answered exactly from the cumulative sum of the leaves.
        bad = (leaves >= self.capacity) | (self._sum[nodes] <= 0.0)
        if np.any(bad):
            leaves = leaves.copy()
            leaves[bad] = self._exact_prefix(np.asarray(values, dtype=np.float64).reshape(-1)[bad])
        return leaves

    def _exact_prefix(self, values: np.ndarray) -> np.ndarray:
        cumsum = np.cumsum(self._sum[self._size : self._size + self.capacity])
        v = np.clip(values, 0.0, np.nextafter(cumsum[-1], 0.0))
        return np.minimum(np.searchsorted(cumsum, v, side="right"), self.capacity - 1).astype(np.int64)

    def sample(self, batch_size: int, rng: np.random.Generator) -> np.ndarray:
        """Stratified proportional sampling (Schaul et al. 2016, App. B.2.1).

        The range [0, total) is split into ``batch_size`` equal segments and one value is drawn uniformly
        from each, so each draw picks leaf ``i`` with probability ``p_i / total`` overall while the batch
        covers the priority mass more evenly than independent draws.

        :param batch_size: number of leaves to draw.
        :param rng: the random generator.
        :return: leaf indices, shape (batch_size,), int64.
        """
        if batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {batch_size}")
        segment = self._sum[1] / batch_size
        values = (np.arange(batch_size, dtype=np.float64) + rng.random(batch_size)) * segment
        return self.find_prefix_sum(values)
