"""A fill-reducing order of the states for the banded Newton matrix of large models.

The Radau IIA step solves with ``M = I - h (A kron J)`` (3n x 3n).  For a
model of more than :data:`~ehspcs_sym.codegen.c_functions.DENSE_LIMIT`
states the generated step stores ``M`` banded: the states are put in reverse
Cuthill-McKee order (Cuthill & McKee 1969; George & Liu, *Computer Solution
of Large Sparse Positive Definite Systems*, 1981, sec. 4.3), which keeps the
non-zeros of ``J + J^T`` near the diagonal, and the three stages of each
state are kept together, so that row and column ``3 position[i] + s`` hold
state ``i``, stage ``s``.  Banded LU with partial pivoting fills only inside
the band (and ``lower`` more super-diagonals), so the band is the fill.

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
    lower: int                 # sub-diagonals of M (3n x 3n)
    upper: int                 # super-diagonals of M
    state_bandwidth: int       # max |position[r] - position[c]| over the non-zeros of J

    @property
    def storage(self) -> int:
        """Doubles of the banded factors: ``(2 lower + upper + 1) * 3n`` (LAPACK's layout)."""
        return (2 * self.lower + self.upper + 1) * 3 * len(self.position)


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
    lower = max([3 * d + 2 for d in offsets if d >= 0], default=0)  # a non-zero of J fills a 3 x 3 block
    upper = max([-3 * d + 2 for d in offsets if d <= 0], default=0)
    return BandLayout(tuple(position), lower, upper, max((abs(d) for d in offsets), default=0))
