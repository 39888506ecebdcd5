"""Spanning forests over the face graph of a triangle mesh, walked level by level.

Tools that carry a branch from face to face (rotation consistency of the morph, the blend and
the log-exp cage) walk a spanning tree of the face adjacency: each face takes the branch
nearest to its parent's. The trees are returned as levels (faces at the same depth), so one
vectorised step serves a whole level and the loop runs over the depth, not the face count.
"""

from typing import NamedTuple

import numpy as np
import scipy.sparse as sp
from scipy.sparse import csgraph


class Forest(NamedTuple):
    """count : number of trees (connected components of the face graph)
    labels : (m,) tree of each face
    parent : (m,) parent face, -1 at roots
    levels : list of face-index arrays by depth, ``levels[0]`` the roots; the parents of each
        level are in earlier levels
    """

    count: int
    labels: np.ndarray
    parent: np.ndarray
    levels: list


def tree_depth(parent):
    """Hops from every node to its root in a forest of parent pointers (negative at roots), by
    pointer jumping: each round adds the ancestor's hops and jumps to its ancestor, so the loop
    runs log2(depth) vectorised rounds."""
    parent = np.where(parent >= 0, parent, -1)
    hops = (parent >= 0).astype(np.int64)
    ancestor = parent.copy()
    live = np.flatnonzero(ancestor >= 0)
    while live.size:
        up = ancestor[live]
        hops[live] += hops[up]  # both right-hand sides read the previous round
        ancestor[live] = ancestor[up]
        live = live[ancestor[live] >= 0]
    return hops


def spanning_forest(m, pairs, cost=None, root_key=None, tree="shortest"):
    """Spanning trees of the face graph, one per connected component.

    Parameters
    ----------
    m : number of faces
    pairs : (k, 2) adjacent face pairs (``mesh.face_adjacency``)
    cost : (k,) non-negative cost of crossing each pair, or None for hop counts; the trees
        follow the cheapest paths (e.g. the smallest rotation jumps)
    root_key : (m,) each tree's root is its face with the smallest key (None: the first face)
    tree : "shortest" (shortest-path trees from the roots: breadth-first for hop counts) or
        "minimum" (minimum spanning trees of the costs: every face is reached over the
        cheapest crossings first, so the costliest, least reliable pairs are the ones left
        out, as in quality-guided phase unwrapping)

    Returns
    -------
    Forest
    """
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    i, j = pairs[:, 0], pairs[:, 1]
    # Strictly positive weights: a zero would read as no edge, and every parent then comes
    # strictly before its child.
    weight = np.ones(len(pairs)) if cost is None else np.asarray(cost, np.float64) + 1e-9
    graph = sp.coo_matrix((weight, (i, j)), shape=(m, m)).tocsr()
    if tree == "minimum":
        # Shortest paths within a tree are the tree's own paths: the search below then gives
        # the tree's parent pointers.
        graph = csgraph.minimum_spanning_tree(graph.maximum(graph.T))
    elif tree != "shortest":
        raise ValueError(f"tree: expected 'shortest' or 'minimum', got {tree!r}")
    count, labels = csgraph.connected_components(graph, directed=False)
    key = np.zeros(m) if root_key is None else np.asarray(root_key, dtype=np.float64)
    order = np.lexsort((key, labels))
    roots = order[np.searchsorted(labels[order], np.arange(count))]
    _, parent, _ = csgraph.dijkstra(graph, directed=False, indices=roots,
                                    return_predecessors=True, min_only=True)
    parent = np.where(parent >= 0, parent, -1).astype(np.int64)
    depth = tree_depth(parent)
    level_order = np.argsort(depth, kind="stable")
    bounds = np.searchsorted(depth[level_order], np.arange(0, depth.max(initial=0) + 2))
    levels = [level_order[lo:hi] for lo, hi in zip(bounds[:-1], bounds[1:])]
    return Forest(count, labels, parent, levels)
