"""A fill-reducing order of the states for the banded Newton systems of large models.

The Radau IIA step solves with ``M = I - h (A kron J)`` (3n x 3n).  For a
model of more than :data:`~ehspcs_sym.codegen.c_functions.DENSE_LIMIT`
states the generated step transforms the stages (Hairer & Wanner, *Solving
ODEs II*, sec. IV.8) and factors two banded systems instead: ``g I - h J``
(n x n) and the real form of ``(a + i b) I - h J`` (2n x 2n, the two parts
of each state together).  The states are put in reverse Cuthill-McKee order
(Cuthill & McKee 1969; George & Liu, *Computer Solution of Large Sparse
Positive Definite Systems*, 1981, sec. 4.3), which keeps the non-zeros of
``J + J^T`` near the diagonal.  Banded LU with partial pivoting fills only
inside the band (and ``lower`` more super-diagonals), so the band is the fill.

The pattern is static (known when the C is generated), so the order is
computed here once and written into the C as a static array.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class BandLayout:
    """Where each state goes and the bandwidths of the Newton matrix in that order."""

    position: tuple[int, ...]  # position[i]: the place of state i
    lower: int                 # sub-diagonals of J in that order
    upper: int                 # super-diagonals of J in that order
    state_bandwidth: int       # max |position[r] - position[c]| over the non-zeros of J

    @property
    def pair_bandwidths(self) -> tuple[int, int]:
        """Sub- and super-diagonals of the 2n x 2n pair system: J's doubled, at least 1 (its 2 x 2 blocks)."""
        return max(2 * self.lower, 1), max(2 * self.upper, 1)

    @property
    def storage(self) -> int:
        """Doubles of the banded factors, LAPACK's layout: ``n (2 l + u + 1) + 2n (2 l2 + u2 + 1)``."""
        n = len(self.position)
        lower2, upper2 = self.pair_bandwidths
        return n * (2 * self.lower + self.upper + 1) + 2 * n * (2 * lower2 + upper2 + 1)


def _neighbours(n: int, entries: Sequence[tuple[int, int]]) -> list[list[int]]:
    adjacent: list[set[int]] = [set() for _ in range(n)]
    for r, c in entries:
        if r != c:
            adjacent[r].add(c)
            adjacent[c].add(r)
    return [sorted(a) for a in adjacent]


def _levels(root: int, neighbours: list[list[int]]) -> list[list[int]]:
    """Breadth-first level structure of root's component."""
    seen, levels, frontier = {root}, [], [root]
    while frontier:
        levels.append(frontier)
        following = []
        for node in frontier:
            for other in neighbours[node]:
                if other not in seen:
                    seen.add(other)
                    following.append(other)
        frontier = following
    return levels


def _pseudo_peripheral(start: int, neighbours: list[list[int]]) -> int:
    """A node of (nearly) maximal eccentricity in start's component (George & Liu's algorithm)."""
    node, depth = start, len(_levels(start, neighbours))
    for _ in range(8):  # converges in two or three rounds in practice
        last = _levels(node, neighbours)[-1]
        candidate = min(last, key=lambda k: (len(neighbours[k]), k))
        candidate_depth = len(_levels(candidate, neighbours))
        if candidate_depth <= depth:
            break
        node, depth = candidate, candidate_depth
    return node


def reverse_cuthill_mckee(n: int, entries: Sequence[tuple[int, int]]) -> list[int]:
    """The states in reverse Cuthill-McKee order of the symmetric pattern of ``entries``."""
    neighbours = _neighbours(n, entries)
    degree = [len(a) for a in neighbours]
    visited = [False] * n
    order: list[int] = []
    for start in sorted(range(n), key=lambda k: (degree[k], k)):
        if visited[start]:
            continue
        root = _pseudo_peripheral(start, neighbours)
        visited[root] = True
        queue = deque([root])
        while queue:
            node = queue.popleft()
            order.append(node)
            for other in sorted((k for k in neighbours[node] if not visited[k]), key=lambda k: (degree[k], k)):
                visited[other] = True
                queue.append(other)
    return order[::-1]


def band_layout(n: int, entries: Sequence[tuple[int, int]]) -> BandLayout:
    """The reverse Cuthill-McKee layout of the Newton matrix for the pattern ``entries`` of J."""
    order = reverse_cuthill_mckee(n, entries)
    position = [0] * n
    for place, state in enumerate(order):
        position[state] = place
    offsets = [position[r] - position[c] for r, c in entries]
    lower = max([d for d in offsets if d >= 0], default=0)
    upper = max([-d for d in offsets if d <= 0], default=0)
    return BandLayout(tuple(position), lower, upper, max((abs(d) for d in offsets), default=0))
