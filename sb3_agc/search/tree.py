"""A batch of search trees held as arrays, one tree per root, with pure selection, expansion and backup steps.

Node 0 of every tree is its root. A node is an action taken at its depth; the tree is open-loop: each simulation
re-simulates its path from the root with fresh (or common) noise, so a node's value is the mean return of the
simulations through it.
"""

import numpy as np


def widen_limit(visits: np.ndarray, k: float, alpha: float) -> np.ndarray:
    """Progressive widening: a node with N visits may hold m = floor(k * N^alpha) children (at least one)."""
    return np.maximum(1, np.floor(k * np.power(visits, alpha)).astype(np.int64))


def normalise(q: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Min-max normalise Q over each row's valid entries to [0, 1] (0.5 where they are all equal); costs span orders
    of magnitude across states, so PUCT's constant only means something on this scale."""
    lo = np.where(valid, q, np.inf).min(axis=1, keepdims=True)
    hi = np.where(valid, q, -np.inf).max(axis=1, keepdims=True)
    span = hi - lo
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(span > 0, (q - lo) / span, 0.5)
    return np.where(valid, out, 0.0)


class Trees:
    """``n`` trees of at most ``max_nodes`` nodes, each with at most ``max_children`` children.

    :param n: number of trees (roots)
    :param max_nodes: node capacity per tree
    :param max_children: child capacity per node
    """

    def __init__(self, n: int, max_nodes: int, max_children: int):
        self.n = n
        self.visits = np.zeros((n, max_nodes), dtype=np.int64)
        self.pending = np.zeros((n, max_nodes), dtype=np.int64)  # selected in the current wave, not backed up yet
        self.value_sum = np.zeros((n, max_nodes))
        self.action = np.full((n, max_nodes), np.nan)
        self.children = np.full((n, max_nodes, max_children), -1, dtype=np.int64)
        self.n_children = np.zeros((n, max_nodes), dtype=np.int64)
        self.size = np.ones(n, dtype=np.int64)
        self.weight = np.ones((n, max_children))  # the root children's exploration weights (Dirichlet noise)
        self.trees = np.arange(n)

    def child_stats(self, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """For one node per tree: child ids ``[n, M]``, completed visits, and Q (nan where unvisited)."""
        ids = self.children[self.trees, nodes]
        safe = np.maximum(ids, 0)
        visits = np.where(ids >= 0, self.visits[self.trees[:, None], safe], 0)
        with np.errstate(invalid="ignore", divide="ignore"):
            q = np.where(visits > 0, self.value_sum[self.trees[:, None], safe] / visits, np.nan)
        return ids, visits, q

    def select(self, nodes: np.ndarray, proposals: np.ndarray, k: float, alpha: float, c: float, root: bool) -> np.ndarray:
        """One simulation step down every tree: widen ``nodes`` with ``proposals`` where allowed, else pick by PUCT.

        Marks the chosen children (and, at the root, the root) pending and returns their ids.
        """
        t = self.trees
        if root:
            self.pending[t, nodes] += 1
        total = self.visits[t, nodes] + self.pending[t, nodes]
        count = self.n_children[t, nodes]
        expand = count < np.minimum(widen_limit(total, k, alpha), self.children.shape[2])

        ids, visits, q = self.child_stats(nodes)
        valid = ids >= 0
        pending = np.where(valid, self.pending[t[:, None], np.maximum(ids, 0)], 0)
        seen = valid & (visits > 0)
        qn = normalise(np.nan_to_num(q), seen)
        # A child with only pending visits scores as its visited siblings' mean.
        mean = np.where(seen.any(axis=1), qn.sum(axis=1) / np.maximum(seen.sum(axis=1), 1), 0.5)
        qn = np.where(seen, qn, mean[:, None])
        weight = self.weight if root else 1.0
        score = qn + c * weight * np.sqrt(np.maximum(total, 1))[:, None] / (1 + visits + pending)
        picked = ids[t, np.argmax(np.where(valid, score, -np.inf), axis=1)]

        new = self.size.copy()
        grow = np.flatnonzero(expand)
        self.children[grow, nodes[grow], count[grow]] = new[grow]
        self.n_children[grow, nodes[grow]] += 1
        self.action[grow, new[grow]] = proposals[grow]
        self.size[grow] += 1
        chosen = np.where(expand, new, picked)
        self.pending[t, chosen] += 1
        return chosen

    def backup(self, trees: np.ndarray, path: list[np.ndarray], returns: list[np.ndarray]) -> None:
        """Add each simulation's returns to the nodes on its path (and its root), clearing their pending marks.

        :param trees: the tree of each simulation
        :param path: per tree level, the node each simulation went through
        :param returns: per tree level, the discounted return from that level on
        """
        np.add.at(self.visits, (trees, 0), 1)
        np.add.at(self.value_sum, (trees, 0), returns[0])
        np.add.at(self.pending, (trees, 0), -1)
        for nodes, ret in zip(path, returns, strict=False):
            np.add.at(self.visits, (trees, nodes), 1)
            np.add.at(self.value_sum, (trees, nodes), ret)
            np.add.at(self.pending, (trees, nodes), -1)
