"""Hungarian assignment on a similarity matrix with a gate (paper Sec. III-E).

Example:
    >>> import numpy as np
    >>> sim = np.array([[0.9, 0.8], [0.85, 0.1]])
    >>> m, ut, ud = assign(sim, min_similarity=0.2)
    >>> m.tolist(), ut.tolist(), ud.tolist()
    ([[0, 1], [1, 0]], [], [])
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment


def assign(similarity: np.ndarray, min_similarity: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Maximum-similarity one-to-one assignment (Hungarian); pairs below ``min_similarity`` are not allowed.

    Args:
        similarity: ``(K, N)`` tracklet-by-detection similarities (0 = gated out).
        min_similarity: the gate; a pair needs ``similarity >= min_similarity`` (and > 0).

    Returns:
        ``matches`` ``(M, 2)`` rows of (tracklet, detection) indices, and the unmatched tracklet and
        detection indices.
    """
    k, n = similarity.shape
    allowed = (similarity >= min_similarity) & (similarity > 0)
    if k == 0 or n == 0 or not allowed.any():
        return np.zeros((0, 2), np.int64), np.arange(k), np.arange(n)
    # Maximum-weight matching with weights ``similarity - min_similarity`` (>= 0 where allowed): a
    # forbidden pair costs 0, the same as leaving both unmatched, so the solver's complete assignment
    # never trades one good pair for two poor ones just to match more (a +cost for forbidden pairs would).
    cost = np.where(allowed, min_similarity - similarity, 0.0)
    rows, cols = linear_sum_assignment(cost)
    ok = allowed[rows, cols]
    matches = np.stack([rows[ok], cols[ok]], 1).astype(np.int64)
    return matches, _unmatched(k, matches[:, 0]), _unmatched(n, matches[:, 1])


def _unmatched(size: int, matched: np.ndarray) -> np.ndarray:
    """The indices ``0 … size-1`` not in ``matched``, ascending (``np.setdiff1d`` without its sort)."""
    free = np.ones(size, bool)
    free[matched] = False
    return np.flatnonzero(free)
