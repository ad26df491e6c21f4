"""Camera-motion compensation: the image motion between consecutive frames of an airborne camera.

An airborne camera pans, tilts, zooms and shakes, and all of it moves every UAV in the image at once: most of a
motion predictor's remaining error on real swarm footage is this shared motion. :class:`CameraMotion` estimates a
similarity transform (rotation, uniform scale, translation) ``A`` ``(2, 3)`` that maps pixel ``p`` of the previous
frame to ``A[:, :2] p + A[:, 2]`` in the current one; the tracker warps its histories and forecasts by it before
predicting and matching (:meth:`sctmot.tracking.SCTTracker.apply_camera_motion`), so SMTP extrapolates the UAVs'
own motion.

Methods (``CMCConfig.method``):

- ``sparse`` (default when on): corners of the previous frame away from the tracked boxes (UAVs move on their
  own), followed into the current frame by pyramidal Lucas-Kanade optical flow, a RANSAC similarity fit (the
  global-motion compensation of BoT-SORT);
- ``ecc``: OpenCV's enhanced-correlation-coefficient alignment of the two (downscaled) frames, an affine motion
  model: slower, and it needs no corners (a clear sky has few);
- ``none``: the identity.

Frames are converted to grey and downscaled by ``downscale`` first; a failed estimate (too few corners, no
convergence) is the identity, counted in :attr:`CameraMotion.failures`.

With ``verify`` (default) an estimate must also explain the pixels: the previous frame warped by it must be closer
to the current frame (mean absolute difference of the lightly blurred, downscaled frames outside the tracked boxes)
than the previous frame left where it was. On a hazy, textureless sky the corners lie on sensor noise and the fit
is noise; such an estimate explains nothing, and using it moves every history by a wrong offset, which is worse
than no compensation (BENCHMARKS.md, "Camera-motion compensation"). A rejected estimate, counted in
:attr:`CameraMotion.rejected`, is replaced by the previous frame's motion if that explains the frame (the camera
keeps panning: switching between compensating and not jolts every history by the pan's step), else by the
identity (the camera stopped).

Example:
    >>> import numpy as np, cv2
    >>> rng = np.random.default_rng(0)
    >>> img = cv2.GaussianBlur((rng.random((240, 320)) * 255).astype(np.uint8), (0, 0), 2)
    >>> img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    >>> shifted = cv2.warpAffine(img, np.float32([[1, 0, 6.0], [0, 1, -4.0]]), (320, 240))
    >>> cmc = CameraMotion(CMCConfig("sparse"))
    >>> _ = cmc.estimate(img)
    >>> np.round(cmc.estimate(shifted)[:, 2]).tolist()
    [6.0, -4.0]
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import cv2
import numpy as np

from sctmot.config import check_ranges
from sctmot.errors import SctmotError

__all__ = ["CMC_METHODS", "CMCConfig", "CameraMotion", "apply_affine"]

CMC_METHODS = ("none", "sparse", "ecc")
IDENTITY = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


@dataclass
class CMCConfig:
    """Settings of :class:`CameraMotion` (defaults chosen on the SynthSwarm val split, seed 0: at 2x downscale and
    corner quality 0.01 a clear sky gave too few corners in 39 % of the frames; see BENCHMARKS.md).

    Attributes:
        method: ``none``, ``sparse`` or ``ecc`` (module docstring).
        downscale: frames are shrunk by this factor before estimating (speed; the transform is scaled back).
        max_corners, quality, min_distance: ``cv2.goodFeaturesToTrack`` settings (``sparse``).
        box_margin: tracked boxes are masked out grown by this factor of their size (``sparse``).
        ransac_px: RANSAC reprojection threshold in (downscaled) pixels (``sparse``).
        min_inliers: fewer inlier corners than this and the estimate is the identity (``sparse``).
        ecc_iterations, ecc_eps: ECC's stopping criteria (``ecc``).
        verify: keep an estimate only if it explains the current frame better than the identity (module docstring).
    """

    method: str = "sparse"
    downscale: float = 4.0
    max_corners: int = 400
    quality: float = 0.001
    min_distance: int = 8
    box_margin: float = 0.5
    ransac_px: float = 1.5
    min_inliers: int = 8
    ecc_iterations: int = 50
    ecc_eps: float = 1e-4
    verify: bool = True

    #: Intervals of the numeric fields (:func:`sctmot.config.check_ranges`; the ints not listed are >= 0:
    #: ``max_corners`` 0 is OpenCV's "no limit").
    RANGES: ClassVar[dict[str, str]] = {
        "downscale": "[1, inf)",
        "quality": "(0, 1)",
        "box_margin": "[0, inf)",
        "ransac_px": "(0, inf)",
        "min_inliers": "[2, )",  # a similarity transform needs two points
        "ecc_iterations": "[1, )",
        "ecc_eps": "(0, inf)",
    }

    def __post_init__(self) -> None:
        if self.method not in CMC_METHODS:
            raise SctmotError(f"cmc method must be one of {', '.join(CMC_METHODS)}, got {self.method!r}")
        check_ranges(self, "cmc config", self.RANGES)


_BLURS = (1.0, float(np.sqrt(3.0)))  # sigma 1, then 1 more by sqrt(3): sigma 2 in all


def _blurred(image: np.ndarray) -> list[np.ndarray]:
    """``image`` as float32 after each blur of ``_BLURS`` in turn (sigma 1 and 2 px)."""
    out, x = [], image.astype(np.float32)
    for sigma in _BLURS:
        x = cv2.GaussianBlur(x, (0, 0), sigma)
        out.append(x)
    return out


def _explains(
    prev: np.ndarray, prev_blur: list[np.ndarray], cur_blur: list[np.ndarray], mask: np.ndarray | None, a: np.ndarray
) -> bool:
    """Whether ``prev`` warped by ``a`` ``(2, 3)`` (downscaled pixels) is closer to the current frame than ``prev``
    itself, in mean absolute difference over ``mask``, at both blurs (``prev_blur`` and ``cur_blur``: the frames'
    :func:`_blurred`).

    Both scales must agree: at sigma 1 the bilinear resampling of the warp smooths the sensor noise of ``prev``,
    which alone makes a warp fitted to noise look closer (a fit to pure noise passes about four times in ten); at
    sigma 2 it rejects more true slow motion on a hazy sky (BENCHMARKS.md, "A check that the estimate explains the
    frame").
    """
    size = (prev.shape[1], prev.shape[0])
    warped = cv2.warpAffine(prev, a.astype(np.float32), size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    keep = slice(None) if mask is None or not mask.any() else mask > 0
    w = warped.astype(np.float32)
    for sigma, p, c in zip(_BLURS, prev_blur, cur_blur, strict=True):
        w = cv2.GaussianBlur(w, (0, 0), sigma)
        if not np.abs(w - c)[keep].mean() < np.abs(p - c)[keep].mean():
            return False
    return True


def apply_affine(a: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``points`` ``(..., 2)`` mapped by the ``(2, 3)`` affine ``a``."""
    return points @ a[:, :2].T + a[:, 2]


class CameraMotion:
    """Frame-to-frame camera motion, one :meth:`estimate` per frame (see the module docstring)."""

    def __init__(self, config: CMCConfig | None = None) -> None:
        self.config = config or CMCConfig()
        self.reset()

    def reset(self) -> None:
        """Forget the previous frame (the next estimate is the identity)."""
        self._prev: np.ndarray | None = None
        self._prev_blur: list[np.ndarray] = []
        self._prev_mask: np.ndarray | None = None
        self.failures = 0
        self.rejected = 0
        self._last = IDENTITY.copy()  # the last motion returned, in downscaled pixels
        self.frames = 0

    def estimate(self, image: np.ndarray, boxes: np.ndarray | None = None) -> np.ndarray:
        """The ``(2, 3)`` transform from the previous frame's pixels to ``image``'s (identity for the first frame).

        Args:
            image: ``(H, W, 3)`` uint8 BGR (or ``(H, W)`` grey).
            boxes: ``(N, 4)`` xyxy boxes of moving objects in ``image``, kept out of the corners used for the next
                estimate (or give them later, once tracked, with :meth:`mask_boxes`).
        """
        c = self.config
        self.frames += 1
        if c.method == "none":
            return IDENTITY.copy()
        grey = image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)
        s = c.downscale
        size = (max(1, round(grey.shape[1] / s)), max(1, round(grey.shape[0] / s)))  # a frame of a few pixels too
        small = cv2.resize(grey, size, interpolation=cv2.INTER_AREA)
        mask = self._mask(small.shape, boxes, s)
        prev, prev_mask, prev_blur = self._prev, self._prev_mask, self._prev_blur
        self._prev, self._prev_mask = small, mask
        self._prev_blur = cur_blur = _blurred(small) if c.verify else []
        if prev is None or prev.shape != small.shape:
            self._last = IDENTITY.copy()
            return IDENTITY.copy()
        a = self._sparse(prev, small, prev_mask) if c.method == "sparse" else self._ecc(prev, small)
        if a is not None and not (np.isfinite(a).all() and abs(np.linalg.det(a[:, :2])) > 1e-6):
            a = None  # a degenerate fit (NaN, collapsed scale): no estimate, which the tracker would refuse
        if a is None:
            self.failures += 1
            return IDENTITY.copy()
        if c.verify and not _explains(prev, prev_blur, cur_blur, prev_mask, a):
            self.rejected += 1
            # the camera keeps its last motion (a pan goes on) if that explains the frame, else it stopped
            moving = not np.array_equal(self._last, IDENTITY)  # the identity cannot explain more than itself
            a = self._last if moving and _explains(prev, prev_blur, cur_blur, prev_mask, self._last) else IDENTITY
        self._last = a.astype(np.float64)
        a = self._last.copy()
        a[:, 2] *= s  # translation back to full-resolution pixels (rotation and scale are resolution-free)
        return a

    def mask_boxes(self, boxes: np.ndarray) -> None:
        """Keep ``boxes`` ``(N, 4)`` (the objects tracked in the last estimated frame) out of the next estimate."""
        if self._prev is not None:
            self._prev_mask = self._mask(self._prev.shape, boxes, self.config.downscale)

    def _mask(self, shape: tuple[int, ...], boxes: np.ndarray | None, s: float) -> np.ndarray:
        mask = np.full(shape, 255, np.uint8)
        if boxes is None or not len(boxes):
            return mask
        b = np.asarray(boxes, np.float64) / s
        wh = (b[:, 2:] - b[:, :2]) * self.config.box_margin
        lo = np.floor(b[:, :2] - wh).astype(int).clip(0)
        hi = np.ceil(b[:, 2:] + wh).astype(int)
        for (x1, y1), (x2, y2) in zip(lo, hi, strict=True):
            mask[y1:y2, x1:x2] = 0
        return mask

    def _sparse(self, prev: np.ndarray, cur: np.ndarray, mask: np.ndarray | None) -> np.ndarray | None:
        c = self.config
        pts = cv2.goodFeaturesToTrack(prev, c.max_corners, c.quality, c.min_distance, mask=mask)
        if pts is None or len(pts) < c.min_inliers:
            return None
        nxt, status, _ = cv2.calcOpticalFlowPyrLK(prev, cur, pts, None, winSize=(21, 21), maxLevel=3)
        ok = status.reshape(-1) == 1
        if ok.sum() < c.min_inliers:
            return None
        a, inliers = cv2.estimateAffinePartial2D(pts[ok], nxt[ok], method=cv2.RANSAC, ransacReprojThreshold=c.ransac_px)
        if a is None or inliers is None or int(inliers.sum()) < c.min_inliers:
            return None
        return a

    def _ecc(self, prev: np.ndarray, cur: np.ndarray) -> np.ndarray | None:
        c = self.config
        warp = np.eye(2, 3, dtype=np.float32)
        criteria = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, c.ecc_iterations, c.ecc_eps)
        try:
            _, warp = cv2.findTransformECC(prev, cur, warp, cv2.MOTION_AFFINE, criteria, None, 1)
        except cv2.error:
            return None
        return warp  # cur(warp(p)) ~ prev(p): warp maps previous-frame pixels into the current frame
