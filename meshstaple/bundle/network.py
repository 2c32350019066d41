"""Who hooks whom in a bundle, and what a lift of the tool takes along.

For every neighbouring pair (reference points closer than the sum of the
bounding radii, from :class:`scipy.spatial.cKDTree`) the kernel
:func:`meshstaple._kernels.links.links_block` gives the static reciprocal
engagement of Sec. 3 and the directed link "j hangs from i": translating j
straight down relative to i, j runs into i before the engagement is lost
(the ``blocked`` trap test of Eq. 7 with the bounce direction fixed to -z).
The same test links bundle particles to the tool's staples.

The lifted set is every particle that reaches a tool staple through
"hangs from" links (a breadth-first search from the tool down the links);
the picked-up fraction is its share of N.
"""

from __future__ import annotations

from dataclasses import dataclass

import networkx as nx
import numpy as np
from scipy.spatial import cKDTree

from meshstaple._kernels.links import links_block
from meshstaple._kernels.threads import run_ranges
from meshstaple.bundle.pour import Bundle
from meshstaple.model.tbt import capsule_pair

__all__ = ["Links", "find_links", "pair_links", "lifted"]


def pair_links(pair, rot1, pos1, rot2, pos2, pairs) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(engaged, j hangs from i, gap) for index pairs (P, 2) of set 1 (rot1, pos1) and set 2 (rot2, pos2).

    ``pair`` is the :class:`~meshstaple._kernels.tbt.Pair` of the two designs
    (:func:`~meshstaple.model.tbt.capsule_pair`); rotations (n, 3, 3),
    reference points (n, 3). The gap is the centreline distance less
    rho (negative for an overlap).
    """
    pairs = np.ascontiguousarray(pairs, dtype=np.int64).reshape(-1, 2)
    k = len(pairs)
    engaged = np.zeros(k, dtype=np.bool_)
    hangs = np.zeros(k, dtype=np.bool_)
    gap = np.zeros(k)
    r1 = np.ascontiguousarray(np.asarray(rot1, dtype=np.float64).reshape(-1, 9))
    r2 = np.ascontiguousarray(np.asarray(rot2, dtype=np.float64).reshape(-1, 9))
    p1 = np.ascontiguousarray(pos1, dtype=np.float64)
    p2 = np.ascontiguousarray(pos2, dtype=np.float64)
    run_ranges(lambda a, b: links_block(pair, r1, p1, r2, p2, pairs, a, b, engaged, hangs, gap), k)
    return engaged, hangs, gap


@dataclass(frozen=True)
class Links:
    """The links of one bundle.

    Attributes
    ----------
    n : int
        Bundle particles (nodes 0..n-1); tool staples are nodes n, n+1, ...
    pairs : (P, 2) int
        Neighbouring bundle pairs (i < j).
    engaged : (P,) bool
        Reciprocal engagement of each pair.
    hangs : (H, 2) int
        Directed links (i, j): j hangs from i; i may be a tool staple (>= n).
    min_gap : float
        Smallest centreline distance less rho over all neighbouring pairs
        (bundle-bundle and tool-bundle) [length]; negative means an overlap.
    tool_nodes : tuple of int
    """

    n: int
    pairs: np.ndarray
    engaged: np.ndarray
    hangs: np.ndarray
    min_gap: float
    tool_nodes: tuple

    def graph(self) -> nx.DiGraph:
        """Directed "hangs from" graph: an edge i -> j when j hangs from i."""
        g = nx.DiGraph()
        g.add_nodes_from(range(self.n + len(self.tool_nodes)))
        g.add_edges_from(map(tuple, self.hangs))
        return g

    def degrees(self) -> dict:
        """Mean degrees over the bundle's particles: engaged partners, particles it hangs from, that hang from it."""
        n = self.n
        eng = np.bincount(self.pairs[self.engaged].ravel(), minlength=n)[:n]
        inside = self.hangs[(self.hangs < n).all(axis=1)]
        hangs_from = np.bincount(inside[:, 1], minlength=n)[:n]
        holds = np.bincount(inside[:, 0], minlength=n)[:n]
        return {"engaged": float(eng.mean()), "hangs_from": float(hangs_from.mean()), "holds": float(holds.mean()),
                "engaged_histogram": np.bincount(eng).tolist(), "hangs_from_histogram": np.bincount(hangs_from).tolist()}

    def largest_cluster(self) -> dict:
        """Largest connected cluster of bundle particles: by engagement, and by "hangs from" links (undirected)."""
        out = {}
        for name, edges in (("engaged", self.pairs[self.engaged]),
                            ("hangs", self.hangs[(self.hangs < self.n).all(axis=1)])):
            g = nx.Graph()
            g.add_nodes_from(range(self.n))
            g.add_edges_from(map(tuple, edges))
            out[name] = max((len(c) for c in nx.connected_components(g)), default=0)
        return out


def lifted(links: Links) -> np.ndarray:
    """Sorted bundle particles that reach a tool staple through "hangs from" links."""
    g = links.graph()
    reached = set()
    for t in links.tool_nodes:
        reached |= nx.descendants(g, t)
    return np.array(sorted(i for i in reached if i < links.n), dtype=np.int64)


def find_links(bundle: Bundle, crossing: str = "centreline") -> Links:
    """Engagement and "hangs from" links of every neighbouring pair of a bundle, and to its tool."""
    p = bundle.particle
    n = bundle.n
    pair = capsule_pair(p, crossing)
    tree = cKDTree(bundle.positions)
    pairs = np.array(sorted(tree.query_pairs(2.0 * p.bounding_radius)), dtype=np.int64).reshape(-1, 2)
    engaged, down, gap = pair_links(pair, bundle.rotations, bundle.positions, bundle.rotations, bundle.positions,
                                    pairs)
    up = pair_links(pair, bundle.rotations, bundle.positions, bundle.rotations, bundle.positions, pairs[:, ::-1])[1]
    hangs = [pairs[down], pairs[up][:, ::-1]]
    gaps = [gap]
    tool_nodes = ()
    if bundle.tool is not None:
        tool = bundle.tool
        tool_pair = capsule_pair(tool.particle, crossing, other=p)
        near = cKDTree(tool.positions).query_ball_point(bundle.positions,
                                                       p.bounding_radius + tool.particle.bounding_radius)
        tp = np.array([(t, j) for j, ts in enumerate(near) for t in ts], dtype=np.int64).reshape(-1, 2)
        _, t_down, t_gap = pair_links(tool_pair, tool.rotations, tool.positions, bundle.rotations, bundle.positions,
                                      tp)
        hangs.append(np.stack([tp[t_down, 0] + n, tp[t_down, 1]], axis=1))
        gaps.append(t_gap)
        tool_nodes = tuple(range(n, n + len(tool.positions)))
    all_gaps = np.concatenate(gaps)
    return Links(n, pairs, engaged, np.concatenate(hangs).reshape(-1, 2).astype(np.int64),
                 float(all_gaps.min()) if len(all_gaps) else float("inf"), tool_nodes)
