"""Timestamp association of two streams (RGB with depth, left with right camera): by
nearest timestamp within ``max_dt`` after adding ``offset`` to the second stream's
stamps, each index used at most once, as the TUM benchmark's ``associate.py`` does
(greedy on the smallest differences)."""

from __future__ import annotations

import numpy as np


def associate(
    first: np.ndarray, second: np.ndarray, max_dt: float = 0.02, offset: float = 0.0
) -> list[tuple[int, int]]:
    """Index pairs (i, j) matching ``first[i]`` with ``second[j] + offset``.

    Greedy on increasing |difference|, each index used once, differences above
    ``max_dt`` rejected; pairs sorted by i."""
    if max_dt <= 0:
        raise ValueError(f"max_dt must be positive, got {max_dt}")
    a = np.asarray(first, dtype=float)
    b = np.asarray(second, dtype=float) + offset
    if len(a) == 0 or len(b) == 0:
        return []
    # Every pair within max_dt is a candidate, as in associate.py: when ``second`` is
    # denser than ``first``, a neighbour taken by another image leaves the next one.
    order = np.argsort(b, kind="stable")
    b_sorted = b[order]
    lo = np.searchsorted(b_sorted, a - max_dt, side="left")
    hi = np.searchsorted(b_sorted, a + max_dt, side="right")
    candidates: list[tuple[float, int, int]] = []
    for i in range(len(a)):
        for j in order[lo[i] : hi[i]]:
            d = abs(a[i] - b[j])
            if d < max_dt:
                candidates.append((d, i, j))
    candidates.sort()
    used_a: set[int] = set()
    used_b: set[int] = set()
    pairs = []
    for _, i, j in candidates:
        if i in used_a or j in used_b:
            continue
        used_a.add(i)
        used_b.add(j)
        pairs.append((int(i), int(j)))
    return sorted(pairs)
