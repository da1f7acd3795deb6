"""Small graph helpers over index arrays (no per-node Python objects)."""

from __future__ import annotations

import numpy as np


def pair_nodes(nodes: np.ndarray, breaks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs of segments joined through an end node shared by exactly two ends, neither of them a
    break: ``(a (P,), b (P,))`` segment indices. ``nodes`` (S, 2) (-1: free), ``breaks`` (S, 2)."""
    slot_node = nodes.reshape(-1)
    ok = (slot_node >= 0) & ~breaks.reshape(-1)
    slots = np.flatnonzero(ok)
    order = slots[np.argsort(slot_node[slots], kind="stable")]
    sn = slot_node[order]
    start = np.ones(len(sn), dtype=bool)
    start[1:] = sn[1:] != sn[:-1]
    first = np.flatnonzero(start)
    count = np.diff(np.append(first, len(sn)))
    two = first[count == 2]
    return order[two] >> 1, order[two + 1] >> 1


def components(n: int, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """(n,) int64 connected-component label of each of ``n`` nodes joined by the undirected
    links ``a[i]``-``b[i]`` (labels 0 .. C-1)."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    if n == 0:
        return np.zeros(0, np.int64)
    graph = coo_matrix((np.ones(len(a), dtype=np.int8), (a, b)), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)
