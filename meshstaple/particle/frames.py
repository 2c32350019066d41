"""Cross-section frames carried along a backbone by mitre reflections."""

from __future__ import annotations

from collections import deque

import numpy as np

__all__ = ["transport_frames", "any_perpendicular", "best_fit_normal"]


def any_perpendicular(d: np.ndarray, prefer: np.ndarray | None = None) -> np.ndarray:
    """A unit vector perpendicular to unit ``d``, as close to ``prefer`` as possible."""
    candidates = [] if prefer is None else [prefer]
    candidates += [np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])]
    for c in candidates:
        v = c - d * (c @ d)
        n = np.linalg.norm(v)
        if n > 1e-6:
            return v / n
    raise AssertionError("unreachable: three axes cannot all be parallel to d")


def best_fit_normal(nodes: np.ndarray) -> np.ndarray:
    """Unit normal of the least-squares plane through points, (3,) float.

    The right singular vector of the centred points with the smallest
    singular value, signed so that its largest component is positive; +z
    when the points do not span a plane (fewer than 3, or collinear).
    """
    centred = nodes - nodes.mean(axis=0)
    if len(nodes) < 3 or np.linalg.matrix_rank(centred, tol=1e-12 * (np.abs(centred).max() + 1e-300)) < 2:
        return np.array([0.0, 0.0, 1.0])
    _, _, vt = np.linalg.svd(centred)
    n = vt[2]
    return n if n[np.argmax(np.abs(n))] > 0 else -n


def transport_frames(nodes: np.ndarray, edges: np.ndarray) -> np.ndarray:
    """Cross-section frames (u, v) for each edge, (m, 2, 3) float.

    Frames are propagated breadth-first from edge 0. Across a node joining an
    edge arriving along ``d_in`` to one leaving along ``d_out``, the frame is
    mirrored in the bisecting (mitre) plane, normal to ``d_in + d_out``, which
    maps the first edge onto the second: mirrored rectangles meet exactly on
    that plane. Zero-length edges inherit their parent's frame.
    """
    m = len(edges)
    frames = np.zeros((m, 2, 3))
    if m == 0:
        return frames
    vec = nodes[edges[:, 1]] - nodes[edges[:, 0]]
    lengths = np.linalg.norm(vec, axis=1)
    dirs = np.where(lengths[:, None] > 0, vec / np.where(lengths > 0, lengths, 1.0)[:, None], 0.0)
    incident: dict[int, list[int]] = {}
    for e, (i, j) in enumerate(edges):
        incident.setdefault(int(i), []).append(e)
        incident.setdefault(int(j), []).append(e)
    normal = best_fit_normal(nodes)
    done = np.zeros(m, dtype=bool)
    for root in range(m):
        if done[root]:
            continue
        d = dirs[root] if lengths[root] > 0 else np.array([1.0, 0.0, 0.0])
        v = any_perpendicular(d, normal)
        frames[root] = (np.cross(v, d), v)
        done[root] = True
        queue = deque([root])
        while queue:
            e = queue.popleft()
            for node in edges[e]:
                node = int(node)
                d_in = dirs[e] if edges[e, 1] == node else -dirs[e]
                for f in incident[node]:
                    if done[f]:
                        continue
                    d_out = dirs[f] if edges[f, 0] == node else -dirs[f]
                    frames[f] = _mirror(frames[e], d_in, d_out) if lengths[f] > 0 and lengths[e] > 0 else frames[e]
                    if lengths[f] > 0:
                        frames[f] = _orthonormalise(frames[f], dirs[f])
                    done[f] = True
                    queue.append(f)
    return frames


def _mirror(frame: np.ndarray, d_in: np.ndarray, d_out: np.ndarray) -> np.ndarray:
    n = d_out + d_in
    norm = np.linalg.norm(n)
    if norm < 1e-12:
        return frame.copy()
    n = n / norm
    return frame - 2.0 * np.outer(frame @ n, n)


def _orthonormalise(frame: np.ndarray, d: np.ndarray) -> np.ndarray:
    u = frame[0] - d * (frame[0] @ d)
    if np.linalg.norm(u) < 1e-9:
        # inherited across a zero-length edge with u along the new edge
        u = np.cross(frame[1], d) if np.linalg.norm(np.cross(frame[1], d)) > 1e-9 else any_perpendicular(d)
    u /= np.linalg.norm(u)
    v = np.cross(d, u)
    if v @ frame[1] < 0:
        v = -v
    return np.stack([u, v])
