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

**M_A**: mean cosine similarity between a detection's part embeddings and the tracklet's window
bank, mapped to [0, 1] by ``(1 + cos) / 2``; ``M_A = 1`` when no embeddings are given.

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

    Args:
        predicted: ``(K, A, 2)`` centres of the current frame predicted at the last A frames.
        valid: ``(K, A)`` which of those predictions exist.
        det_centers: ``(N, 2)`` detection centres.
        track_scale: ``(K,)`` tracklet box sizes ``sqrt(w h)`` in pixels.
        lost: ``(K,)`` frames since each tracklet's last detection (0 when seen last frame).
        params: sigma, gate, recency, lost_growth, min_size.
    """
    k, n = predicted.shape[0], det_centers.shape[0]
    if k == 0 or n == 0:
        return np.zeros((k, n))
    scale = np.maximum(track_scale, params.min_size)[:, None, None]  # (K, 1, 1)
    diff = predicted[:, :, None, :] - det_centers[None, None, :, :]  # (K, A, N, 2)
    dist = np.sqrt((diff**2).sum(-1)) / scale  # (K, A, N)
    sigma = params.sigma * (1.0 + params.lost_growth * lost)[:, None, None]  # (K, 1, 1)
    weights = np.where(valid, params.recency ** np.arange(valid.shape[1]), 0.0)  # (K, A)
    weights = weights / np.maximum(weights.sum(1, keepdims=True), 1e-12)
    sim = np.einsum("ka,kan->kn", weights, np.exp(-0.5 * (dist / sigma) ** 2))
    mean_dist = np.einsum("ka,kan->kn", weights, dist)
    return np.where(mean_dist <= params.gate * sigma[:, :, 0], sim, 0.0)


def appearance_similarity(det_embeds: np.ndarray, bank: np.ndarray, bank_valid: np.ndarray) -> np.ndarray:
    """M_A ``(K, N)``: mean part-wise cosine similarity to each tracklet's window bank, in [0, 1].

    Args:
        det_embeds: ``(N, n, d)`` part embeddings of the detections.
        bank: ``(K, W, n, d)`` the tracklets' embeddings over the window.
        bank_valid: ``(K, W)`` which bank entries hold a real detection's embedding.
    """
    det = _unit(det_embeds)  # (N, n, d)
    trk = _unit(bank)  # (K, W, n, d)
    cos = np.einsum("jpd,kwpd->kwj", det, trk) / det.shape[1]  # (K, W, N), mean over parts
    w = bank_valid.astype(np.float64)
    mean = np.einsum("kw,kwj->kj", w, cos) / np.maximum(w.sum(1, keepdims=True), 1.0)
    return np.where(w.sum(1, keepdims=True) > 0, (1.0 + mean) / 2.0, 1.0)


def fuse(m_a: np.ndarray | None, m_s: np.ndarray) -> np.ndarray:
    """``M_F = M_A ⊗ M_S`` (paper Eq. 24, element-wise product); ``M_A = 1`` when absent."""
    return m_s if m_a is None else m_a * m_s


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)
