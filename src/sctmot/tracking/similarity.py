"""Association similarities of paper Sec. III-E: spatial M_S, appearance M_A, fused M_F (Eq. 24).

``M_F = M_A ⊗ M_S`` (Eq. 24), all ``(K, N)`` for K tracklets and N detections, values in [0, 1].

**M_S** (DESIGN §2; HOMATracker's exact cost is not public). The displacement between detection j
and tracklet k's predicted centre, normalised by the tracklet's box size ``s_k = sqrt(w h)``, turned
into a Gaussian similarity, and averaged over the sliding window: the tracklet's centre for the
current frame was predicted at each of the last A frames (from the history ending there, ``a + 1``
frames ahead), so

    M_S[k, j] = sum_a w_a exp(-d_kja^2 / (2 sigma_k^2)) / sum_a w_a,
    d_kja = ||c_j - c_hat_{k,a}|| / s_k,   w_a = recency^a,   sigma_k = sigma (1 + lost_growth * lost_k)

with ``lost_k`` the frames since tracklet k was last detected. Entries whose recency-weighted mean
normalised distance exceeds ``gate * sigma_k`` are set to 0 (the gate).

**M_A**: the tracklet's appearance bank (its last T' confident part embeddings) is pooled per part by the
multi-frame posture attention (:func:`~sctmot.models.appearance.posture_attention`); M_A is the mean over parts of
the cosine similarity between a detection's parts and the pooled ones, mapped to [0, 1] by ``(1 + cos) / 2`` and
raised to ``weight`` (1: Eq. 24 as written; 0: motion only). ``M_A = 1`` without embeddings or for a tracklet
with none yet.

Example:
    >>> import numpy as np
    >>> pred = np.array([[[10.0, 10.0]]]); valid = np.ones((1, 1), bool)
    >>> ms = spatial_similarity(pred, valid, np.array([[12.0, 10.0], [40.0, 10.0]]), np.array([4.0]),
    ...                         np.zeros(1), SpatialParams(sigma=1.0, gate=3.0))
    >>> np.round(ms, 3).tolist()
    [[0.882, 0.0]]
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass
class SpatialParams:
    """Parameters of M_S (see module docstring).

    ``sigma`` is the similarity's width in box sizes: too wide, and a false positive next to a missed UAV takes
    over its tracklet; too narrow, and a fast turn breaks it. The default was picked on training sequences only.
    """

    sigma: float = 0.6
    gate: float = 3.0
    recency: float = 0.5
    lost_growth: float = 0.05
    min_size: float = 4.0


def spatial_similarity(
    predicted: np.ndarray,
    valid: np.ndarray,
    det_centers: np.ndarray,
    track_scale: np.ndarray,
    lost: np.ndarray,
    params: SpatialParams,
) -> np.ndarray:
    """M_S ``(K, N)`` from windowed predictions.

    Only the pairs that can pass the gate are evaluated (:func:`gate_candidates`), so the cost grows with the
    swarm, not with K·N; a pair that passes has the value the formula gives it (the window's terms summed in age
    order), every other pair is 0.

    Args:
        predicted: ``(K, A, 2)`` centres of the current frame predicted at the last A frames.
        valid: ``(K, A)`` which of those predictions exist.
        det_centers: ``(N, 2)`` detection centres.
        track_scale: ``(K,)`` tracklet box sizes ``sqrt(w h)`` in pixels.
        lost: ``(K,)`` frames since each tracklet's last detection (0 when seen last frame).
        params: sigma, gate, recency, lost_growth, min_size.
    """
    k, n = predicted.shape[0], det_centers.shape[0]
    out = np.zeros((k, n))
    if k == 0 or n == 0:
        return out
    scale = np.maximum(track_scale, params.min_size)  # (K,)
    sigma = params.sigma * (1.0 + params.lost_growth * lost)  # (K,)
    weights = np.where(valid, params.recency ** np.arange(valid.shape[1]), 0.0)  # (K, A)
    weights = (weights / np.maximum(weights.sum(1, keepdims=True), 1e-12)).T  # (A, K)
    by_age = predicted.transpose(1, 0, 2)  # (A, K, 2)
    if k * n <= _ALL_PAIRS:  # a small frame: looking for candidates would cost more than it saves
        col = (slice(None), slice(None), None)
        return _gated(by_age[col], det_centers, scale[:, None], sigma[:, None], weights[col], params.gate)
    rows, cols = gate_candidates(predicted, weights.T, det_centers, params.gate * sigma * scale)
    if len(rows):
        take = np.take  # (a copy like fancy indexing, several times faster on these layouts)
        g = take(by_age, rows, 1), take(det_centers, cols, 0), scale[rows], sigma[rows], take(weights, rows, 1)
        out[rows, cols] = _gated(*g, params.gate)
    return out


def _gated(
    predicted: np.ndarray, centers: np.ndarray, scale: np.ndarray, sigma: np.ndarray, w: np.ndarray, gate: float
) -> np.ndarray:
    """M_S of the pairs laid out by broadcasting ``predicted`` ``(A, *X, 2)`` against ``centers`` ``(*X, 2)``, with
    ``scale``, ``sigma`` ``X`` and the normalised weights ``w`` ``(A, *X)``: ``X`` is ``(K, N)`` for every pair or
    ``(C,)`` for a list of pairs. A pair's value does not depend on the layout: every step is elementwise and the
    sums over the window are running sums (``np.add.accumulate``), one age after the other."""
    dist = np.sqrt(_squared_norm(predicted - centers)) / scale  # (A, *X)
    sim = np.add.accumulate(w * np.exp(-0.5 * (dist / sigma) ** 2), 0)[-1]
    mean_dist = np.add.accumulate(w * dist, 0)[-1]
    return np.where(mean_dist <= gate * sigma, sim, 0.0)


#: Up to this many (tracklet, detection) pairs M_S evaluates them all instead of looking for candidates.
_ALL_PAIRS = 128


def gate_candidates(
    predicted: np.ndarray, weights: np.ndarray, det_centers: np.ndarray, radius: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Every (tracklet, detection) pair that can pass M_S's gate, as index arrays ``(C,)`` (and some that cannot).

    Pair (k, j) passes when ``sum_a w_a d_a <= gate * sigma_k`` (``d_a = D_a / scale_k`` with ``D_a`` the pixel
    distance from prediction a to the detection). With ``r`` the tracklet's first weighted prediction and ``e_a``
    the distance from prediction a to it, the triangle inequality gives ``D_a >= D_r - e_a``, so a pair that passes
    has ``D_r <= (radius_k + sum_a w_a e_a) / sum_a w_a`` (the weights sum to 1 unless all are below 1e-12),
    ``radius_k = gate * sigma_k * scale_k``: a disc around one point per tracklet (the weights favour the recent
    predictions, so older and farther ones widen it little). The discs
    are searched through the detections sorted along their wider axis (one strip per tracklet), with a relative
    margin of 1e-6 for rounding. A tracklet with no weighted prediction or a non-finite one (its row of M_S is 0)
    has no candidates.

    Args:
        predicted: ``(K, A, 2)`` predictions; weights: ``(K, A)`` their normalised weights (0: not valid).
        det_centers: ``(N, 2)`` detections.
        radius: ``(K,)`` the gate's radius in pixels.
    """
    has = weights > 0
    if has[:, 0].all():  # the tracker's case: every tracklet has this frame's forecast
        ref = predicted[:, 0]
    else:
        ref = predicted[np.arange(len(predicted)), has.argmax(1)]  # (K, 2)
    with np.errstate(invalid="ignore", over="ignore", divide="ignore"):  # non-finite: the tracklet is dropped below
        spread = (weights * np.sqrt(_squared_norm(predicted - ref[:, None]))).sum(1)
        reach = (radius + spread) / weights.sum(1) * (1 + 1e-6) + 1e-6
    trk = np.flatnonzero(np.isfinite(reach) & np.isfinite(ref).all(1) & has.any(1))
    axis = int(np.ptp(det_centers[:, 1]) > np.ptp(det_centers[:, 0]))
    order = np.argsort(det_centers[:, axis], kind="stable")
    xs = det_centers[:, axis][order]
    x, r = ref[trk, axis], reach[trk]
    lo, hi = np.searchsorted(xs, x - r, "left"), np.searchsorted(xs, x + r, "right")
    count = hi - lo
    total = int(count.sum())
    if total == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    rows = np.repeat(trk, count)
    cols = order[np.arange(total) + np.repeat(lo - np.cumsum(count) + count, count)]  # strip k: lo_k, lo_k + 1, ...
    near = _squared_norm(np.take(det_centers, cols, 0) - np.take(ref, rows, 0)) <= reach[rows] ** 2
    return rows[near], cols[near]


def appearance_similarity(
    det_embeds: np.ndarray, bank: np.ndarray, bank_valid: np.ndarray, temperature: float = 0.1, weight: float = 1.0
) -> np.ndarray:
    """M_A ``(K, N)`` in [0, 1]: detections' parts against each tracklet's posture-pooled bank.

    Args:
        det_embeds: ``(N, n, d)`` part embeddings of the detections.
        bank: ``(K, W, n, d)`` the tracklets' appearance banks.
        bank_valid: ``(K, W)`` which bank entries hold an embedding.
        temperature: the posture attention's softmax temperature.
        weight: exponent on the mapped similarity (0: all ones).
    """
    import torch

    from sctmot.models.appearance import posture_attention
    from sctmot.models.threads import intra_op_threads

    k, n = bank.shape[0], det_embeds.shape[0]
    if k == 0 or n == 0 or weight == 0:
        return np.ones((k, n))
    valid = torch.from_numpy(bank_valid)
    with intra_op_threads(1):  # a few small ops: half the time of waking a pool, the same numbers
        pooled = posture_attention(torch.from_numpy(_unit(bank)), valid, temperature).numpy()  # (K, n, d)
    cos = np.einsum("jpd,kpd->kj", _unit(det_embeds), pooled) / det_embeds.shape[1]  # (K, N), mean over parts
    m_a = ((1.0 + cos) / 2.0) ** weight
    return np.where(bank_valid.any(1, keepdims=True), m_a, 1.0)


def fuse(m_a: np.ndarray | None, m_s: np.ndarray) -> np.ndarray:
    """``M_F = M_A ⊗ M_S`` (paper Eq. 24, element-wise product); ``M_A = 1`` when absent."""
    return m_s if m_a is None else m_a * m_s


def _squared_norm(v: np.ndarray) -> np.ndarray:
    """``(v ** 2).sum(-1)`` over a last axis of 2 (the same one addition), without a reduction's cost per row."""
    sq = v**2
    return sq[..., 0] + sq[..., 1]


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)
