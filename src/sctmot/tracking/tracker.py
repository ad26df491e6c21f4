"""The SCT-MOT online tracker (paper Sec. III-E) with a swappable motion predictor.

Per frame t:

1. **Predict.** Every tracklet's centre at t is predicted from its frame-contiguous history.
   Tracklets with at least T (= the predictor's ``history``, 8) frames of history go through the
   configured predictor (``smtp``, ``eqmotion``, ``kalman``, ``cv``) in **one batched call**
   (the whole swarm is one batch item, which is what lets SMTP couple the agents); shorter ones use
   the ``fallback`` (constant velocity), batched per history length. A frame where a tracklet is not
   detected stores its prediction, so lost tracklets keep moving where they are looked for.
2. **High-confidence stage.** Detections with ``score >= high_thresh`` are matched to the
   confirmed tracklets (those missed for fewer than ``max_lost`` frames: the lost-track buffer) by
   Hungarian assignment on ``M_F = M_A ⊗ M_S`` (Eq. 24; :mod:`sctmot.tracking.similarity`) over the
   sliding window of ``window`` = T' = 16 frames, gated by ``min_similarity``.
3. **Re-find stage** (with appearance embeddings and ``refind_similarity`` > 0). Confirmed tracklets still
   unmatched are matched to the remaining high-confidence detections on M_A alone, for pairs whose appearance
   similarity reaches ``refind_similarity``, exceeds the detection's similarity to every other confirmed
   tracklet by ``refind_margin``, and whose distance to the prediction is within ``refind_radius`` box sizes
   times ``sqrt(1 + frames lost)``: a UAV that reappears outside M_S's gate after a gap gets its id back
   instead of a new one.
4. **Low-confidence stage.** Detections with ``low_thresh <= score < high_thresh`` are matched by
   IoU only, to the confirmed tracklets seen at t−1 and still unmatched (their box moved to the
   predicted centre); unmatched low-confidence detections are dropped, so they never start tracklets.
5. **Births.** In the first frame with detections, high-confidence detections become tracklets
   directly (paper: first-frame initialisation). Later, unmatched high-confidence detections with
   ``score >= new_track_thresh`` start tentative tracklets, which are first matched (by M_S) after
   the confirmed ones, are confirmed after ``min_hits`` consecutive detections and are deleted when
   missed before that (this is what keeps one-frame false positives out of the output).

Confirmed tracklets detected in the current frame are reported with their detection boxes
(optionally smoothed towards the prediction, ``smoothing``); with ``report_lost`` > 0, those missed for
at most that many frames are reported too, at their predicted position.

Example (reported boxes are the detections: no smoothing towards the prediction):
    >>> import numpy as np
    >>> trk = SCTTracker(TrackerConfig(predictor="cv", smoothing=0.0), image_size=(640, 480))
    >>> for f in range(1, 4):
    ...     out = trk.update(np.array([[10.0 + 2 * f, 10, 20 + 2 * f, 20, 0.9]]))
    >>> out.tolist()
    [[16.0, 10.0, 26.0, 20.0, 1.0, 0.9]]
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from sctmot.boxes import detached, iou_matrix, real_array
from sctmot.config import check_argument, from_dict, to_dict, with_overrides
from sctmot.errors import SctmotError
from sctmot.io.mot import MAX_COORD
from sctmot.io.weights import bundled_weights, resolve_weights
from sctmot.motion import MotionPredictor, build_predictor
from sctmot.tracking.association import assign
from sctmot.tracking.base import TRACKERS, frame_number
from sctmot.tracking.similarity import (
    SpatialParams,
    appearance_similarity,
    fuse,
    spatial_similarity,
)
from sctmot.tracking.tracklet import TrackletBank

#: The spatial similarities M_S can be (:attr:`TrackerConfig.association`).
ASSOCIATIONS = ("spatial", "iou")
#: The longest sliding window T' (frames; the paper's is 16): every tracklet keeps this many frames of centres, sizes
#: and part vectors, allocated up front.
MAX_WINDOW = 1000


@dataclass
class TrackerConfig:
    """Every setting of :class:`SCTTracker` (YAML presets ``sctmot/configs/tracker*.yaml`` override these).

    Attributes:
        predictor: motion predictor for tracklets with T frames of history (registry name).
        weights: weights file (or bundled name) for a learned predictor (``None``: its bundled weights).
        fallback: predictor for shorter tracklets (analytic, any history length).
        window: T', the sliding window in frames (history kept per tracklet, M_S and M_A banks).
        max_lost: the lost-track buffer: a tracklet missed for this many frames is dropped.
        high_thresh: score splitting high- from low-confidence detections.
        low_thresh: detections below it are ignored.
        new_track_thresh: unmatched high-confidence detections at or above it start tracklets.
        min_similarity: gate on M_F in the high-confidence stage.
        low_iou: minimum IoU in the low-confidence stage.
        min_hits: consecutive detections that confirm a tentative tracklet.
        smoothing: reported boxes are pulled towards the prediction by this weight (0: detection boxes).
        smooth_history: the motion predictor sees the smoothed (reported) centres instead of the raw detection
            centres: less detector jitter in the histories it extrapolates.
        report_lost: confirmed tracklets missed for at most this many frames are still reported, at
            their predicted position while it is inside the image (0: only tracklets detected in the frame).
        spatial: M_S parameters (:class:`~sctmot.tracking.similarity.SpatialParams`).
        appearance_weight: exponent on M_A in M_F = M_A ⊗ M_S (1: Eq. 24 as written; 0: appearance ignored).
            The default 2 and ``refind_similarity`` 0.9 were picked on the detector's output on the 24 SynthSwarm
            training sequences (``benchmarks/appearance_tracking.py``); without embeddings neither has an effect.
        posture_temperature: softmax temperature of the posture attention pooling a tracklet's appearance bank
            (the appearance branch's ``posture_temperature``, which the pipeline copies here).
        refind_similarity: M_A a re-find pair needs (0: no re-find stage).
        refind_margin: ... and by how much that M_A must exceed the detection's M_A to every other confirmed
            tracklet: where embeddings carry no identity (one look for the whole swarm) nothing is re-found.
        refind_radius: the re-find stage's reach in box sizes (grows with ``sqrt(1 + frames lost)``).
        association: M_S of the high-confidence and tentative stages: ``spatial`` (SCT-MOT's Gaussian similarity
            to the forecast centre, :func:`~sctmot.tracking.similarity.spatial_similarity`) or ``iou`` (the IoU of
            the last box moved to the forecast centre with the detection: the general IoU/score base of the
            paper's fusion ablation, standing for FairMOT; the same predictor, appearance and stages).
    """

    predictor: str = "smtp"
    weights: str | None = None
    fallback: str = "cv"
    window: int = 16
    max_lost: int = 50
    high_thresh: float = 0.5
    low_thresh: float = 0.1
    new_track_thresh: float = 0.6
    min_similarity: float = 0.1
    low_iou: float = 0.2
    min_hits: int = 2
    smoothing: float = 0.3
    report_lost: int = 3
    smooth_history: bool = True
    spatial: SpatialParams = field(default_factory=SpatialParams)
    appearance_weight: float = 2.0
    posture_temperature: float = 0.1
    refind_similarity: float = 0.9
    refind_margin: float = 0.05
    refind_radius: float = 6.0
    association: str = "spatial"

    def check(self) -> TrackerConfig:
        """``self`` when every field is in range (NaN fails every range); else one error naming the first field that
        is not. :class:`SCTTracker` calls it, and so do the verbs as soon as they have read ``--config`` and
        ``--set``, before any work.

        Example:
            >>> TrackerConfig(smoothing=float("nan")).check()
            Traceback (most recent call last):
            ...
            sctmot.errors.SctmotError: tracker config: smoothing = nan is out of range
        """
        if not isinstance(self.spatial, SpatialParams):  # a dict is YAML's form; from Python, the dataclass
            raise SctmotError(f"tracker config: spatial must be a SpatialParams, got {type(self.spatial).__name__}")
        from_dict(TrackerConfig, to_dict(self), "tracker config")  # each field of its type (set from Python)
        from sctmot.motion.learned import is_learned

        if is_learned(self.fallback):
            raise SctmotError(
                f"tracker config: fallback = {self.fallback!r} must be an analytic predictor (cv, kalman, ...): it "
                "forecasts the tracklets shorter than the main predictor's T"
            )
        if not 0 <= self.low_thresh <= self.high_thresh <= 1:
            raise SctmotError(
                f"tracker config: need 0 <= low_thresh <= high_thresh <= 1: {self.low_thresh}, {self.high_thresh}"
            )
        if not 2 <= self.window <= MAX_WINDOW or self.min_hits < 1 or self.max_lost < 1:
            raise SctmotError(
                f"tracker config: need 2 <= window <= {MAX_WINDOW}, min_hits >= 1, max_lost >= 1; got "
                f"window={self.window}, min_hits={self.min_hits}, max_lost={self.max_lost}"
            )
        if self.association not in ASSOCIATIONS:
            raise SctmotError(f"tracker config: association = {self.association!r} must be {' or '.join(ASSOCIATIONS)}")
        _check_ranges(self)
        return self


_SHARED: dict[tuple[str, str | None, int], MotionPredictor] = {}


def shared_predictor(name: str, weights: str | Path | None = None) -> MotionPredictor:
    """The tracker's main predictor ``name`` (from ``weights`` when given, else its default or bundled weights),
    loaded once per process and shared by every tracker built with it.

    Predictors hold no per-sequence state, so one loaded SMTP serves many sequences; a weights file rewritten
    since (another modification time) is loaded again.

    Example:
        >>> shared_predictor("kalman") is shared_predictor("kalman")
        True
    """
    from sctmot.motion.learned import is_learned  # torch is imported only when a predictor is built

    if weights is None and is_learned(name):
        weights = bundled_weights(name)
    path = None if weights is None else resolve_weights(weights)
    key = (name, None if path is None else str(path), 0 if path is None else path.stat().st_mtime_ns)
    if key not in _SHARED:
        _SHARED[key] = build_predictor(name, **({} if path is None else {"weights": path}))
    return _SHARED[key]


class TrackMotion:
    """Batched prediction for a :class:`TrackletBank`: learned predictor for long histories, fallback otherwise.

    Args:
        predictor: the main predictor (its ``history`` is T, its ``horizon`` is P).
        fallback: an analytic predictor accepting any history length (its horizon is set to P).
    """

    def __init__(self, predictor: MotionPredictor, fallback: MotionPredictor) -> None:
        self.predictor = predictor
        self.fallback = fallback
        self.history = int(predictor.history)
        self.horizon = int(predictor.horizon)
        self.fallback.horizon = self.horizon
        #: Whether the main predictor was trained with appearance input E (SMTP of ``sctmot train assoc``).
        self.uses_embeddings = bool(predictor.uses_embeddings)

    def predict(self, bank: TrackletBank, image_size: tuple[int, int]) -> np.ndarray:
        """Future centres ``(K, P, 2)`` for frames t..t+P-1 from histories ending at t-1."""
        out = np.zeros((len(bank), self.horizon, 2))
        t = min(self.history, bank.window)
        long = bank.length >= t
        if long.any():
            idx = np.flatnonzero(long)
            pos = bank.centers[idx, -t:][None]  # (1, n, T, 2): the swarm is one batch item
            wh = bank.sizes[idx, -t:][None]
            e = bank.motion_embeds[idx, -t:][None] if bank.motion_embeds.shape[2] else None  # (1, n, T, D)
            out[idx] = self.predictor.predict(pos, np.ones((1, len(idx)), bool), image_size, e, sizes=wh)[0]
        for length in np.unique(bank.length[~long]):
            idx = np.flatnonzero(bank.length == length)
            pos = bank.centers[idx, -length:][None]  # (1, n, L, 2)
            wh = bank.sizes[idx, -length:][None]
            out[idx] = self.fallback.predict(pos, np.ones((1, len(idx)), bool), image_size, sizes=wh)[0]
        return out


@TRACKERS.register("sctmot")
class SCTTracker:
    """Online multi-UAV tracker; see the module docstring for the per-frame steps.

    Args:
        config: settings; defaults to :class:`TrackerConfig` ().
        image_size: ``(width, height)`` of the frames in pixels (learned predictors normalise by it, coasting
            tracks are reported while inside it); required before the first update (here or in :meth:`reset`).
        predictor: an already built main predictor (overrides ``config.predictor``/``weights``); by default the
            process-wide :func:`shared_predictor` of the config's predictor and weights.
    """

    #: The tuning grid of ``bench backend --tune-on`` (dotted TrackerConfig fields; the product is searched).
    search_space: ClassVar[dict[str, list[Any]]] = {
        "high_thresh": [0.4, 0.55],
        "spatial.sigma": [0.45, 0.8],
        "report_lost": [2, 4],
    }
    #: ``params={"predictor": NAME}`` swaps the motion predictor (the ``sctmot+NAME`` ablation rows).
    motion_swappable: ClassVar[bool] = True

    @classmethod
    def from_params(
        cls, image_size: tuple[int, int], params: Mapping[str, Any], config: TrackerConfig | None = None
    ) -> SCTTracker:
        """A tracker for ``image_size`` with ``params`` (dotted :class:`TrackerConfig` fields) over ``config``."""
        return cls(with_overrides(config or TrackerConfig(), dict(params), "tracker params"), image_size)

    def __init__(
        self,
        config: TrackerConfig | None = None,
        image_size: tuple[int, int] | None = None,
        predictor: MotionPredictor | None = None,
    ) -> None:
        check_argument(config, TrackerConfig, "config")
        check_argument(predictor, MotionPredictor, "predictor")
        self.config = config or TrackerConfig()
        c = self.config.check()
        if predictor is None:
            predictor = shared_predictor(c.predictor, c.weights)
        self.motion = TrackMotion(predictor, build_predictor(c.fallback, horizon=predictor.horizon))
        self.reset(image_size)

    def reset(self, image_size: tuple[int, int] | None = None) -> None:
        """Forget every tracklet (ids restart at 1), e.g. before a new sequence; ``image_size`` sets the frame size
        of the next sequence (kept when ``None``)."""
        if image_size is not None:
            self.image_size: tuple[int, int] | None = check_image_size(image_size)
        elif not hasattr(self, "image_size"):
            self.image_size = None
        self.bank: TrackletBank | None = None
        self.frame = 0
        #: For the rows of the last :meth:`update`: True where a tracklet missed in that frame is reported at its
        #: predicted position (``report_lost``), False where it was detected.
        self.coasting = np.zeros(0, bool)
        self._futures: tuple[int, np.ndarray] | None = None

    def predict(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Where every tracklet is expected in the next frame: ``ids`` ``(K,)``, centres ``(K, 2)``, box sizes
        ``(K, 2)`` in pixels (what the detector's fusion hook reads before that frame is detected).

        The forecast is kept and reused by the next :meth:`update`, so asking costs no second prediction.
        """
        if self.bank is None or not len(self.bank):
            return np.zeros(0, np.int64), np.zeros((0, 2)), np.zeros((0, 2))
        return self.bank.ids.copy(), self._forecast(self.frame + 1)[:, 0], self.bank.last_size()

    def apply_camera_motion(self, a: np.ndarray) -> None:
        """Warp every tracklet into the coming frame's pixels by the camera motion ``a`` ``(2, 3)`` (previous
        frame -> this frame, :class:`~sctmot.tracking.cmc.CameraMotion`); call it before :meth:`predict` and
        :meth:`update` of that frame. Histories then hold the UAVs' own motion, which is what the predictor
        extrapolates.

        Raises:
            SctmotError: ``a`` is not a finite (2, 3) affine with an invertible 2x2 part (a (3, 3) matrix with last
                row [0, 0, 1] is taken as its top two rows; a general homography is refused).
        """
        a = camera_motion(a)
        if self.bank is not None and len(self.bank):
            self.bank.warp(a)
        self._futures = None

    def _forecast(self, frame: int) -> np.ndarray:
        """``(K, P, 2)`` forecast from the histories ending at ``frame - 1`` (cached per frame)."""
        if self._futures is None or self._futures[0] != frame:
            self._futures = (frame, self.motion.predict(self.bank, self.image_size))
        return self._futures[1]

    # ------------------------------------------------------------------ public API
    def update(
        self, dets: np.ndarray | None, embeddings: np.ndarray | None = None, frame: int | None = None
    ) -> np.ndarray:
        """Track one frame.

        Args:
            dets: ``(N, 5)`` ``[x1, y1, x2, y2, score]`` (a sixth class column is accepted and ignored).
            embeddings: optional ``(N, d)`` or ``(N, n_parts, d)`` appearance embeddings (M_A); rows of detections
                below ``high_thresh`` are not read (the low-confidence stage matches by IoU).
            frame: the frame number (default: previous + 1); skipped frames count as empty frames.

        Returns:
            ``(M, 6)`` ``[x1, y1, x2, y2, track_id, score]`` for the confirmed tracklets detected in
            this frame, ids from 1, sorted by id.

        Raises:
            SctmotError: malformed detections (wrong shape, NaN/inf, inverted boxes) or embeddings,
                or a frame number that does not increase; the message names the frame.
        """
        frame = self.frame + 1 if frame is None else frame_number(frame)
        if self.image_size is None:
            raise SctmotError(
                f"frame {frame}: the tracker needs the frames' size: SCTTracker(config, image_size=(W, H)) or "
                "tracker.reset(image_size=(W, H))"
            )
        if frame <= self.frame:
            raise SctmotError(f"frame {frame}: frames must increase (last was {self.frame})")
        boxes, scores = check_detections(dets, frame)
        embeds = self._check_embeddings(embeddings, len(boxes), frame)
        # skipped frames are empty frames; once no tracklet is left they change nothing, so a long gap is jumped
        while self.frame < frame - 1 and self.bank is not None and len(self.bank):
            self._step(np.zeros((0, 4)), np.zeros(0), None, self.frame + 1)
        self.frame = max(self.frame, frame - 1)
        return self._step(boxes, scores, embeds, frame)

    # ------------------------------------------------------------------ steps
    def _step(self, boxes: np.ndarray, scores: np.ndarray, embeds: np.ndarray | None, frame: int) -> np.ndarray:
        c = self.config
        self.frame = frame
        keep = scores >= c.low_thresh
        boxes, scores = boxes[keep], scores[keep]
        embeds = None if embeds is None else embeds[keep]
        if self.bank is None:
            if len(boxes) == 0:
                return np.zeros((0, 6))
            dim, parts = (0, 1) if embeds is None else (embeds.shape[2], embeds.shape[1])
            e_dim = dim * parts if self.motion.uses_embeddings else 0
            self.bank = TrackletBank(c.window, self.motion.horizon, dim, parts, e_dim)
            high = scores >= c.high_thresh
            self.bank.add(boxes[high], scores[high], frame, True, None if embeds is None else embeds[high])
            return self._output(frame)
        bank = self.bank
        if embeds is not None and not bank.embed_dim:  # the bank was built without an appearance bank
            raise SctmotError(
                f"frame {frame}: embeddings must be given from the first frame with detections on (got none until "
                f"frame {frame}; reset() the tracker to start again with them)"
            )
        if embeds is not None and (bank.embed_dim, bank.parts) != (embeds.shape[2], embeds.shape[1]):
            raise SctmotError(f"frame {frame}: embeddings changed shape to {embeds.shape[1:]}")
        futures = self._forecast(frame)  # (K, P, 2)
        bank.push_futures(futures)
        bank.advance(futures[:, 0])
        high = scores >= c.high_thresh
        hi_idx, lo_idx = np.flatnonzero(high), np.flatnonzero(~high)

        def observe(trk: np.ndarray, det: np.ndarray, confident: bool = True) -> None:
            e = _rows(embeds, det) if confident else None  # the appearance bank takes confident matches only
            bank.observe(trk, boxes[det], scores[det], frame, e, c.smoothing, c.smooth_history)

        # high-confidence stage: confirmed tracklets in the window vs high detections, on M_F
        conf = np.flatnonzero(bank.confirmed)
        m, _, un_hi = assign(self._fused(conf, boxes[hi_idx], embeds, hi_idx), c.min_similarity)
        observe(conf[m[:, 0]], hi_idx[m[:, 1]])

        # re-find stage: confirmed tracklets still unmatched vs the remaining high detections, on appearance
        if c.refind_similarity > 0 and embeds is not None and bank.embed_dim and len(un_hi):
            left = np.flatnonzero(bank.confirmed & (bank.last_seen < frame))
            m = self._refind(left, boxes[hi_idx[un_hi]], embeds[hi_idx[un_hi]])
            observe(left[m[:, 0]], hi_idx[un_hi[m[:, 1]]])
            un_hi = np.delete(un_hi, m[:, 1])

        # low-confidence stage: IoU with confirmed tracklets seen at t-1, unmatched ones are dropped
        recent = np.flatnonzero(bank.confirmed & (bank.last_seen == frame - 1))
        if len(recent) and len(lo_idx):
            iou = iou_matrix(self._predicted_boxes(recent), boxes[lo_idx])
            m, _, _ = assign(iou, c.low_iou)
            observe(recent[m[:, 0]], lo_idx[m[:, 1]], confident=False)

        # tentative tracklets vs the remaining high detections
        rest = hi_idx[un_hi]
        tent = np.flatnonzero(~bank.confirmed)
        m, _, un_rest = assign(self._fused(tent, boxes[rest], embeds, rest), c.min_similarity)
        observe(tent[m[:, 0]], rest[m[:, 1]])

        # lifecycle: drop missed tentatives and expired tracklets, confirm, give birth
        seen = bank.last_seen == frame
        bank.keep((bank.confirmed & (frame - bank.last_seen < c.max_lost)) | seen)
        bank.confirm(np.flatnonzero(~bank.confirmed & (bank.hits >= c.min_hits)))
        born = rest[un_rest]
        born = born[scores[born] >= c.new_track_thresh]
        bank.add(boxes[born], scores[born], frame, c.min_hits <= 1, _rows(embeds, born))
        return self._output(frame)

    def _fused(
        self, trk: np.ndarray, det_boxes: np.ndarray, embeds: np.ndarray | None, det_idx: np.ndarray
    ) -> np.ndarray:
        """M_F ``(len(trk), len(det_boxes))`` for tracklets ``trk`` of the bank (Eq. 24)."""
        bank = self.bank
        assert bank is not None
        if len(trk) == 0 or len(det_boxes) == 0:
            return np.zeros((len(trk), len(det_boxes)))
        if self.config.association == "iou":  # the general base: IoU of the moved last box
            m_s = iou_matrix(self._predicted_boxes(trk), det_boxes)
        else:
            predicted, valid = bank.current_predictions()
            scale = np.sqrt(np.prod(bank.last_size()[trk], axis=1))
            lost = (self.frame - 1) - bank.last_seen[trk]
            det_centers = (det_boxes[:, :2] + det_boxes[:, 2:]) / 2
            m_s = spatial_similarity(predicted[trk], valid[trk], det_centers, scale, lost, self.config.spatial)
        m_a = None
        if embeds is not None and bank.embed_dim:
            c = self.config
            m_a = appearance_similarity(
                embeds[det_idx], bank.embeds[trk], bank.embed_valid[trk], c.posture_temperature, c.appearance_weight
            )
        return fuse(m_a, m_s)

    def _refind(self, trk: np.ndarray, det_boxes: np.ndarray, det_embeds: np.ndarray) -> np.ndarray:
        """Re-find matches ``(M, 2)`` (rows of ``trk``, rows of ``det_boxes``) on M_A inside the re-find radius."""
        bank = self.bank
        assert bank is not None
        c = self.config
        if len(trk) == 0 or len(det_boxes) == 0:
            return np.zeros((0, 2), np.int64)
        conf = np.flatnonzero(bank.confirmed & bank.embed_valid.any(1))
        m_all = appearance_similarity(det_embeds, bank.embeds[conf], bank.embed_valid[conf], c.posture_temperature)
        m_a = appearance_similarity(det_embeds, bank.embeds[trk], bank.embed_valid[trk], c.posture_temperature)
        # the best M_A of each detection to a confirmed tracklet other than trk[k]: (K, N)
        top2 = np.sort(np.vstack([m_all, np.zeros((2, m_all.shape[1]))]), axis=0)[-2:]  # (2, N), ascending
        is_best = m_a >= top2[1][None]
        rival = np.where(is_best, top2[0][None], top2[1][None])
        distinct = m_a - rival >= c.refind_margin
        lost = (self.frame - 1) - bank.last_seen[trk]
        scale = np.maximum(np.sqrt(np.prod(bank.last_size()[trk], axis=1)), c.spatial.min_size)
        reach = c.refind_radius * scale * np.sqrt(1.0 + lost)  # (K,)
        det_c = (det_boxes[:, :2] + det_boxes[:, 2:]) / 2  # (N, 2)
        dist = np.linalg.norm(bank.centers[trk, -1][:, None] - det_c[None], axis=-1)  # (K, N), to the prediction
        has_bank = bank.embed_valid[trk].any(1, keepdims=True)
        sim = np.where((dist <= reach[:, None]) & has_bank & distinct, m_a, 0.0)
        return assign(sim, c.refind_similarity)[0]

    def _predicted_boxes(self, idx: np.ndarray) -> np.ndarray:
        """Last detected boxes of tracklets ``idx`` moved to their predicted centres ``(n, 4)``."""
        bank = self.bank
        assert bank is not None
        half = bank.last_size()[idx] / 2
        ctr = bank.centers[idx, -1]
        return np.concatenate([ctr - half, ctr + half], 1)

    def _output(self, frame: int) -> np.ndarray:
        bank = self.bank
        assert bank is not None
        lost = frame - bank.last_seen
        w, h = self.image_size
        inside = (bank.centers[:, -1] >= 0).all(1) & (bank.centers[:, -1, 0] < w) & (bank.centers[:, -1, 1] < h)
        sel = np.flatnonzero(bank.confirmed & ((lost == 0) | ((lost <= self.config.report_lost) & inside)))
        sel = sel[np.argsort(bank.ids[sel])]
        boxes = bank.out_box[sel].copy()
        coasting = lost[sel] > 0  # missed this frame: its last box, moved to the predicted centre
        boxes[coasting] = self._predicted_boxes(sel[coasting])
        self.coasting = coasting
        return np.concatenate([boxes, bank.ids[sel, None].astype(np.float64), bank.score[sel, None]], 1)

    # ------------------------------------------------------------------ validation
    @staticmethod
    def _check_embeddings(embeddings: np.ndarray | None, n: int, frame: int) -> np.ndarray | None:
        if embeddings is None or n == 0:
            return None
        want = f"embeddings must be (N, d) or (N, parts, d) numbers with N={n} and d >= 1"
        e = real_array(embeddings)
        if e is None:
            raise SctmotError(f"frame {frame}: {want}, got {type(embeddings).__name__}")
        shape = e.shape
        if e.ndim == 2:
            e = e[:, None, :]  # (N, 1, d)
        if e.ndim != 3 or e.shape[0] != n or e.shape[2] == 0:
            raise SctmotError(f"frame {frame}: {want}, got {shape}")
        if not np.isfinite(e).all():
            raise SctmotError(f"frame {frame}: embeddings contain NaN or infinite values")
        return e


def check_detections(dets: Any, frame: int) -> tuple[np.ndarray, np.ndarray]:
    """Boxes ``(N, 4)`` and scores ``(N,)`` of one frame's detections ``(N, 5|6)`` ``[x1, y1, x2, y2, score(,
    cls)]`` (``None`` or empty: none), else one :class:`SctmotError` naming ``frame``: not numbers (complex ones
    included), another shape, NaN or infinity, beyond 1e9 px, a score outside [0, 1], an inverted box. Every
    tracker behind :data:`~sctmot.tracking.TRACKERS` checks its input with it."""
    if dets is None:
        return np.zeros((0, 4)), np.zeros(0)
    dets = detached(dets)
    try:
        if np.iscomplexobj(dets):
            raise SctmotError(f"frame {frame}: detections must be real numbers, got complex ones")
        d = np.asarray(dets, dtype=np.float64)
    except (TypeError, ValueError):  # text, ragged rows, objects
        raise SctmotError(f"frame {frame}: detections must be numbers, (N, 5|6) [x1,y1,x2,y2,score(,cls)]") from None
    if d.size == 0:
        return np.zeros((0, 4)), np.zeros(0)
    if d.ndim != 2 or d.shape[1] not in (5, 6):
        raise SctmotError(f"frame {frame}: detections must be (N, 5|6) [x1,y1,x2,y2,score(,cls)], got {d.shape}")
    bad = ~np.isfinite(d).all(1)
    if bad.any():
        i = int(np.flatnonzero(bad)[0])
        raise SctmotError(f"frame {frame}: detection {i} has a NaN or infinite value: {d[i].tolist()}")
    far = (np.abs(d[:, :4]) > MAX_COORD).any(1)
    if far.any():
        i = int(np.flatnonzero(far)[0])
        raise SctmotError(f"frame {frame}: detection {i} lies beyond 1e9 px: {d[i, :4].tolist()}")
    out = (d[:, 4] < 0) | (d[:, 4] > 1)
    if out.any():
        i = int(np.flatnonzero(out)[0])
        raise SctmotError(f"frame {frame}: detection {i} has score {d[i, 4]:g}, outside [0, 1]")
    inv = (d[:, 2] <= d[:, 0]) | (d[:, 3] <= d[:, 1])
    if inv.any():
        i = int(np.flatnonzero(inv)[0])
        box = d[i, :4].tolist()
        raise SctmotError(f"frame {frame}: detection {i} is inverted or empty (need x2 > x1, y2 > y1): {box}")
    return d[:, :4].copy(), d[:, 4].copy()


def _check_ranges(c: TrackerConfig) -> None:
    """One error naming the first field of ``c`` outside its range (NaN included)."""
    s = c.spatial
    checks = [
        ("spatial.sigma", s.sigma, s.sigma > 0), ("spatial.gate", s.gate, s.gate > 0),
        ("spatial.recency", s.recency, 0 < s.recency <= 1), ("spatial.lost_growth", s.lost_growth, s.lost_growth >= 0),
        ("spatial.min_size", s.min_size, s.min_size > 0), ("smoothing", c.smoothing, 0 <= c.smoothing < 1),
        ("new_track_thresh", c.new_track_thresh, 0 <= c.new_track_thresh <= 1),
        ("min_similarity", c.min_similarity, 0 <= c.min_similarity <= 1), ("low_iou", c.low_iou, 0 <= c.low_iou <= 1),
        ("report_lost", c.report_lost, c.report_lost >= 0), ("appearance_weight", c.appearance_weight,
         c.appearance_weight >= 0), ("posture_temperature", c.posture_temperature, c.posture_temperature > 0),
        ("refind_similarity", c.refind_similarity, 0 <= c.refind_similarity <= 1),
        ("refind_margin", c.refind_margin, c.refind_margin >= 0), ("refind_radius", c.refind_radius,
         c.refind_radius > 0),
    ]  # fmt: skip
    for name, value, ok in checks:
        if not ok or not math.isfinite(value):  # NaN fails every comparison; infinity is no setting either
            raise SctmotError(f"tracker config: {name} = {value} is out of range")


def camera_motion(a: Any) -> np.ndarray:
    """The camera motion ``a`` of :meth:`SCTTracker.apply_camera_motion` as a float ``(2, 3)`` affine: a finite
    ``(2, 3)``, or a ``(3, 3)`` whose last row is ``[0, 0, 1]`` (its top two rows), with an invertible 2x2 part;
    anything else (a general homography, another shape, text, NaN) is one :class:`SctmotError` naming ``a``.

    Example:
        >>> camera_motion(np.eye(3)).tolist()
        [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
    """
    want = "expected a finite (2, 3) affine [[a, b, tx], [c, d, ty]] (or a (3, 3) with last row [0, 0, 1])"
    m = real_array(a)
    if m is None:
        raise SctmotError(f"camera motion a: {want}, got {type(a).__name__}")
    if m.shape == (3, 3) and np.array_equal(m[2], [0.0, 0.0, 1.0]):
        m = m[:2]
    if m.shape != (2, 3):
        what = "a homography (last row not [0, 0, 1])" if m.shape == (3, 3) else f"shape {m.shape}"
        raise SctmotError(f"camera motion a: {want}, got {what}")
    if not np.isfinite(m).all():
        raise SctmotError(f"camera motion a: {want}, got NaN or infinite values: {m.tolist()}")
    if not abs(np.linalg.det(m[:, :2])) > 1e-12:
        raise SctmotError(f"camera motion a: its 2x2 part is singular (it maps the frame to a line or a point): "
                          f"{m.tolist()}")  # fmt: skip
    return m


def check_image_size(image_size: Any) -> tuple[int, int]:
    """``(width, height)`` as positive ints; anything else (zero, negative, NaN, text, three values) is an error."""
    try:
        if isinstance(image_size, (str, bytes)) or any(isinstance(v, bool | np.bool_) for v in image_size):
            raise TypeError
        w, h = (float(v) for v in image_size)
    except (TypeError, ValueError):
        raise SctmotError(f"tracker image_size must be (width, height) in pixels, got {image_size!r}") from None
    if not (np.isfinite(w) and np.isfinite(h) and w >= 1 and h >= 1):
        raise SctmotError(f"tracker image_size must be positive (width, height), got {tuple(image_size)}")
    return int(w), int(h)


def _rows(x: np.ndarray | None, idx: np.ndarray) -> np.ndarray | None:
    return None if x is None else x[idx]
