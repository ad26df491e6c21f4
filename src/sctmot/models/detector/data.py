"""Training data for the detector: frames of MOTChallenge sequences (``img1/`` + ``gt/gt.txt``).

Augmentation is chosen for targets a few pixels wide: every sample is first scaled exactly as
inference letterboxes it into ``input_size`` and then jittered by a *mild* factor (default
0.75-1.33), so a UAV never shrinks far below the size the detector sees at test time; then a
fixed-size crop (mostly centred near a random UAV), horizontal flip and HSV colour jitter.
Crops keep stride-8 resolution and make CPU training cheap.

Example:
    >>> import numpy as np
    >>> boxes = np.array([[10., 10., 20., 14.]])
    >>> clip_boxes(boxes, (16, 16)).tolist()
    [[10.0, 10.0, 16.0, 14.0]]
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from sctmot.errors import SctmotError
from sctmot.io.mot import MotTable, Sequence
from sctmot.models.detector.postprocess import PAD_VALUE, Letterbox


@dataclass
class AugmentConfig:
    """Augmentation settings (see module docstring).

    Attributes:
        crop: ``(W, H)`` training crop, multiples of 32.
        scale_range: multiplicative jitter on the letterbox scale.
        object_centred: probability that a crop is centred near a random gt box.
        flip: horizontal flip probability.
        hsv: max HSV gains ``(h, s, v)``.
        min_visible: keep a box cut by the crop border if this fraction of its area stays inside.
    """

    crop: tuple[int, int] = (320, 320)
    scale_range: tuple[float, float] = (0.75, 1.33)
    object_centred: float = 0.8
    flip: float = 0.5
    hsv: tuple[float, float, float] = (0.015, 0.5, 0.3)
    min_visible: float = 0.4


def gt_xyxy(table: MotTable) -> np.ndarray:
    """Corner boxes ``(K, 4)`` of the rows to train/score on: the "consider" flag set, class UAV (1) or unset."""
    keep = (table.score != 0) & ((table.cls == 1) | (table.cls == -1))
    return table.select(keep).xyxy


def clip_boxes(xyxy: np.ndarray, size: tuple[int, int]) -> np.ndarray:
    """Clip ``(K, 4)`` corner boxes to a ``(W, H)`` canvas."""
    out = xyxy.copy()
    out[:, [0, 2]] = out[:, [0, 2]].clip(0, size[0])
    out[:, [1, 3]] = out[:, [1, 3]].clip(0, size[1])
    return out


class FrameIndex:
    """All annotated frames of a list of sequences with images, with their gt boxes (original pixels)."""

    def __init__(self, seqs: list[Sequence]) -> None:
        self.items: list[tuple[Sequence, int, np.ndarray]] = []
        for seq in seqs:
            if not seq.has_images:
                raise SctmotError(f"{seq.path}: no images in {seq.info.im_dir}/ (the detector needs frames)")
            gt = seq.load_gt()
            for f in range(1, seq.info.seq_length + 1):
                self.items.append((seq, f, gt_xyxy(gt.at_frame(f))))
        if not self.items:
            raise SctmotError("no frames to train on")

    def __len__(self) -> int:
        return len(self.items)

    def load(self, i: int) -> tuple[np.ndarray, np.ndarray]:
        """``(H, W, 3)`` BGR image and its ``(K, 4)`` gt corner boxes."""
        seq, frame, boxes = self.items[i]
        path = seq.image_path(frame)
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            raise SctmotError(f"{path}: cannot read image")
        return img, boxes


class TrainAugment:
    """Turns a frame and its gt boxes into a ``(crop_H, crop_W, 3)`` RGB crop and cx,cy,w,h boxes."""

    def __init__(self, cfg: AugmentConfig, input_size: tuple[int, int]) -> None:
        self.cfg = cfg
        self.input_size = input_size

    def __call__(self, img: np.ndarray, boxes: np.ndarray, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
        cfg = self.cfg
        h, w = img.shape[:2]
        s = Letterbox.fit((w, h), self.input_size).scale * rng.uniform(*cfg.scale_range)
        nw, nh = max(round(w * s), 1), max(round(h * s), 1)
        img = cv2.resize(img, (nw, nh), interpolation=cv2.INTER_AREA if s < 1 else cv2.INTER_LINEAR)
        boxes = boxes * s
        cw, ch = cfg.crop
        if len(boxes) and rng.random() < cfg.object_centred:
            b = boxes[rng.integers(len(boxes))]
            cx = (b[0] + b[2]) / 2 + rng.uniform(-0.4, 0.4) * cw
            cy = (b[1] + b[3]) / 2 + rng.uniform(-0.4, 0.4) * ch
            x0, y0 = int(round(cx - cw / 2)), int(round(cy - ch / 2))
        else:
            x0 = int(rng.integers(min(0, nw - cw), max(0, nw - cw) + 1))
            y0 = int(rng.integers(min(0, nh - ch), max(0, nh - ch) + 1))
        canvas = np.full((ch, cw, 3), PAD_VALUE, np.uint8)
        sx0, sy0, sx1, sy1 = max(x0, 0), max(y0, 0), min(x0 + cw, nw), min(y0 + ch, nh)
        if sx1 > sx0 and sy1 > sy0:
            canvas[sy0 - y0 : sy1 - y0, sx0 - x0 : sx1 - x0] = img[sy0:sy1, sx0:sx1]
        boxes = boxes - np.array([x0, y0, x0, y0], dtype=np.float64)
        clipped = clip_boxes(boxes, (cw, ch))
        area = np.prod(boxes[:, 2:] - boxes[:, :2], axis=1)
        area_c = np.prod((clipped[:, 2:] - clipped[:, :2]).clip(min=0), axis=1)
        keep = (area_c >= cfg.min_visible * area) & ((clipped[:, 2:] - clipped[:, :2]).min(axis=1) >= 1.0)
        boxes = clipped[keep]
        if rng.random() < cfg.flip:
            canvas = canvas[:, ::-1]
            boxes = np.stack([cw - boxes[:, 2], boxes[:, 1], cw - boxes[:, 0], boxes[:, 3]], 1)
        canvas = hsv_jitter(np.ascontiguousarray(canvas), cfg.hsv, rng)
        cxcywh = np.concatenate([(boxes[:, :2] + boxes[:, 2:]) / 2, boxes[:, 2:] - boxes[:, :2]], 1)
        return canvas[..., ::-1].copy(), cxcywh.reshape(-1, 4)


def hsv_jitter(img: np.ndarray, gains: tuple[float, float, float], rng: np.random.Generator) -> np.ndarray:
    """Random hue/saturation/value gains on a BGR uint8 image (YOLO-style colour augmentation)."""
    r = rng.uniform(-1, 1, 3) * np.asarray(gains) + 1
    hue, sat, val = cv2.split(cv2.cvtColor(img, cv2.COLOR_BGR2HSV))
    x = np.arange(256, dtype=np.float64)
    lut_h = ((x * r[0]) % 180).astype(np.uint8)
    lut_s = np.clip(x * r[1], 0, 255).astype(np.uint8)
    lut_v = np.clip(x * r[2], 0, 255).astype(np.uint8)
    hsv = cv2.merge((cv2.LUT(hue, lut_h), cv2.LUT(sat, lut_s), cv2.LUT(val, lut_v)))
    return cv2.cvtColor(hsv, cv2.COLOR_HSV2BGR)
