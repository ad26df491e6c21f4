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

    k, n = bank.shape[0], det_embeds.shape[0]
    if k == 0 or n == 0 or weight == 0:
        return np.ones((k, n))
    valid = torch.from_numpy(bank_valid)
    pooled = posture_attention(torch.from_numpy(_unit(bank)), valid, temperature).numpy()  # (K, n, d)
    cos = np.einsum("jpd,kpd->kj", _unit(det_embeds), pooled) / det_embeds.shape[1]  # (K, N), mean over parts
    m_a = ((1.0 + cos) / 2.0) ** weight
    return np.where(bank_valid.any(1, keepdims=True), m_a, 1.0)


def fuse(m_a: np.ndarray | None, m_s: np.ndarray) -> np.ndarray:
    """``M_F = M_A ⊗ M_S`` (paper Eq. 24, element-wise product); ``M_A = 1`` when absent."""
    return m_s if m_a is None else m_a * m_s


def _unit(x: np.ndarray) -> np.ndarray:
    return x / np.maximum(np.linalg.norm(x, axis=-1, keepdims=True), 1e-12)
