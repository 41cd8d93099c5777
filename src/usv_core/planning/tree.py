"""Search tree with preallocated vertex arrays (no per-vertex Python objects).

Positions, parents and costs-to-come live in numpy arrays, so Nearest_Neighbor and the near set
are one vectorised squared-distance pass; children lists make re-parenting propagate the cost
change to the whole subtree. Kinodynamic trees also store each vertex's heading and speed and the
steering parameters of the edge from its parent.
"""
from __future__ import annotations

import math

import numpy as np

#: Columns of KinoTree.edge: the EdgeBatch fields needed to rebuild an edge from its parent.
EDGE_FIELDS = ("d1", "length", "vm", "v1", "d2", "duration")


class Tree:
    def __init__(self, capacity: int, root_xy, root_cost: float = 0.0):
        capacity = max(int(capacity), 2)
        self.pos = np.empty((capacity, 2))
        self.parent = np.full(capacity, -1, dtype=np.intp)
        self.cost = np.empty(capacity)
        self.children: list[list[int]] = [[]]
        self.pos[0] = root_xy
        self.cost[0] = root_cost
        self.n = 1

    def _grow(self) -> None:
        cap = 2 * len(self.cost)
        for name in self._array_names():
            old = getattr(self, name)
            new = np.empty((cap,) + old.shape[1:], dtype=old.dtype)
            new[:len(old)] = old
            setattr(self, name, new)

    def _array_names(self) -> tuple[str, ...]:
        return ("pos", "parent", "cost")

    def add(self, xy, parent: int, cost: float) -> int:
        if self.n == len(self.cost):
            self._grow()
        i = self.n
        self.pos[i] = xy
        self.parent[i] = parent
        self.cost[i] = cost
        self.children.append([])
        self.children[parent].append(i)
        self.n += 1
        return i

    def sq_distances(self, x: float, y: float) -> np.ndarray:
        """Squared distances (m^2) from (x, y) to every vertex."""
        p = self.pos[:self.n]
        dx = p[:, 0] - x
        dy = p[:, 1] - y
        return dx * dx + dy * dy

    def nearest(self, x: float, y: float) -> int:
        """Nearest_Neighbor (Euclidean on positions)."""
        return int(np.argmin(self.sq_distances(x, y)))

    def steer(self, x: float, y: float, eta: float) -> tuple[int, float, float, float] | None:
        """Nearest_Neighbor of the sample (x, y) and the point at most `eta` m from it towards the
        sample: (nearest index, x_new, y_new, distance); None when the sample is on the vertex."""
        i = self.nearest(x, y)
        px, py = self.pos[i]
        dx, dy = x - px, y - py
        dist = math.hypot(dx, dy)
        if dist < 1e-9:
            return None
        if dist > eta:
            return i, px + dx * eta / dist, py + dy * eta / dist, eta
        return i, x, y, dist

    def near(self, x: float, y: float, radius: float) -> tuple[np.ndarray, np.ndarray]:
        """(indices, squared distances) of the vertices within `radius` m of (x, y)."""
        d2 = self.sq_distances(x, y)
        idx = np.flatnonzero(d2 <= radius * radius)
        return idx, d2[idx]

    def reparent(self, i: int, new_parent: int, new_cost: float) -> None:
        """Make `new_parent` the parent of i with cost-to-come `new_cost`; shift the subtree."""
        old = int(self.parent[i])
        if old >= 0:
            self.children[old].remove(i)
        self.children[new_parent].append(i)
        self.parent[i] = new_parent
        delta = new_cost - self.cost[i]
        if delta == 0.0:
            return
        stack = [i]
        cost = self.cost
        children = self.children
        while stack:
            j = stack.pop()
            cost[j] += delta
            stack.extend(children[j])

    def path(self, i: int) -> list[int]:
        """Vertex indices from the root to i."""
        out = []
        while i >= 0:
            out.append(int(i))
            i = int(self.parent[i])
        return out[::-1]

    def edges(self) -> np.ndarray:
        """(n-1, 4) segments [x_parent, y_parent, x, y] for display."""
        idx = np.arange(1, self.n)
        return np.column_stack((self.pos[self.parent[idx]], self.pos[idx]))


class KinoTree(Tree):
    """Tree whose vertices are states [x, y, theta, v] (w = 0) joined by steering edges."""

    def __init__(self, capacity: int, root_state, root_cost: float = 0.0):
        super().__init__(capacity, root_state[:2], root_cost)
        cap = len(self.cost)
        self.theta = np.empty(cap)
        self.speed = np.empty(cap)
        self.edge = np.zeros((cap, len(EDGE_FIELDS)))
        self.theta[0] = root_state[2]
        self.speed[0] = root_state[3]

    def _array_names(self) -> tuple[str, ...]:
        return ("pos", "parent", "cost", "theta", "speed", "edge")

    def add_state(self, state, parent: int, cost: float, edge_row) -> int:
        i = self.add(state[:2], parent, cost)
        self.theta[i] = state[2]
        self.speed[i] = state[3]
        self.edge[i] = edge_row
        return i

    def states(self, idx) -> np.ndarray:
        """(len(idx), 4) [x, y, theta, v]."""
        idx = np.asarray(idx, dtype=np.intp)
        return np.column_stack((self.pos[idx], self.theta[idx], self.speed[idx]))
