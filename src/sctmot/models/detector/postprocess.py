"""Inference post-processing: score threshold, class-agnostic NMS (OpenCV), letterbox mapping.

Defaults follow paper Sec. IV-B: confidence threshold 0.01, NMS IoU 0.1.

Example:
    >>> import numpy as np
    >>> lb = Letterbox.fit((100, 50), (64, 64))
    >>> lb.scale, lb.pad
    (0.64, (0, 16))
    >>> lb.to_original(np.array([[0., 16., 64., 48.]])).round(1).tolist()
    [[0.0, 0.0, 100.0, 50.0]]
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
import torch

from sctmot.io.frames import letterbox, letterbox_boxes, letterbox_params, unletterbox_boxes
from sctmot.models.detector.boxes import cxcywh_to_xyxy
from sctmot.models.detector.head import HeadOutput

PAD_VALUE = 114


@dataclass
class Letterbox:
    """Aspect-preserving resize of a ``(W, H)`` image into a ``(W_in, H_in)`` canvas, centred.

    A fitted view of :func:`sctmot.io.frames.letterbox` and its box mappings, so the detector and
    every other consumer of letterboxed frames agree to the pixel.
    """

    scale: float
    pad: tuple[int, int]
    size: tuple[int, int]

    @classmethod
    def fit(cls, image_size: tuple[int, int], input_size: tuple[int, int]) -> Letterbox:
        scale, pad, _ = letterbox_params(image_size, input_size)
        return cls(scale, pad, tuple(input_size))

    def apply(self, image: np.ndarray) -> np.ndarray:
        """``(H, W, 3)`` uint8 image -> ``(H_in, W_in, 3)`` letterboxed uint8."""
        return letterbox(image, self.size, PAD_VALUE)[0]

    def to_original(self, xyxy: np.ndarray) -> np.ndarray:
        """Map ``(N, 4)`` corner boxes from the input canvas back to the original image."""
        return unletterbox_boxes(xyxy, self.scale, self.pad)

    def to_input(self, xyxy: np.ndarray) -> np.ndarray:
        """Map ``(N, 4)`` corner boxes from the original image onto the input canvas."""
        return letterbox_boxes(xyxy, self.scale, self.pad)


@dataclass
class Detections:
    """Detections of one image: ``boxes (N, 4)`` x1,y1,x2,y2 px, ``scores (N,)``, ``classes (N,)``."""

    boxes: torch.Tensor
    scores: torch.Tensor
    classes: torch.Tensor

    def __len__(self) -> int:
        return int(self.scores.shape[0])


def postprocess(
    out: HeadOutput, conf_thresh: float = 0.01, nms_iou: float = 0.1, max_det: int = 300, pre_nms: int = 1000
) -> list[Detections]:
    """Threshold ``sigmoid(obj) * sigmoid(cls)`` and apply class-agnostic NMS, per image.

    At most ``pre_nms`` candidates (the highest scores) enter NMS, whose cost grows with the square of their
    number: on swarm footage a few hundred pass the threshold and nothing changes; on noise every anchor does.
    """
    cls_prob, cls_idx = out.cls_logits.sigmoid().max(-1)  # (B,A)
    scores = out.obj_logits.sigmoid() * cls_prob
    return select(cxcywh_to_xyxy(out.boxes), scores, cls_idx, conf_thresh, nms_iou, max_det, pre_nms)


def select(
    boxes: torch.Tensor,
    scores: torch.Tensor,
    classes: torch.Tensor,
    conf_thresh: float,
    nms_iou: float,
    max_det: int = 300,
    pre_nms: int = 1000,
) -> list[Detections]:
    """Per image: candidates scored above ``conf_thresh`` (at most ``pre_nms``, the best), class-agnostic NMS,
    at most ``max_det`` kept. ``boxes`` ``(B, A, 4)`` xyxy, ``scores`` and ``classes`` ``(B, A)``."""
    results = []
    for b in range(scores.shape[0]):
        keep = scores[b] > conf_thresh
        bx, sc, cl = boxes[b, keep].float(), scores[b, keep].float(), classes[b, keep]
        if sc.numel() > pre_nms:
            top = sc.topk(pre_nms).indices
            bx, sc, cl = bx[top], sc[top], cl[top]
        k = torch.from_numpy(nms(bx.cpu().numpy(), sc.cpu().numpy(), nms_iou)[:max_det]).to(bx.device)
        results.append(Detections(bx[k], sc[k], cl[k]))
    return results


def nms(boxes: np.ndarray, scores: np.ndarray, iou: float) -> np.ndarray:
    """Greedy NMS: the indices of the kept ``(N, 4)`` xyxy ``boxes`` (``scores`` > 0), best score first.

    A box is dropped when its IoU with a better-scored kept box exceeds ``iou``: the rule of torchvision's
    ``ops.nms``, with the same boxes kept in the same order (tests/test_detector_nms.py; also on the detector's
    candidates of 280 SynthSwarm and replayed UAVSwarm frames, an ad-hoc check). OpenCV's ``dnn.NMSBoxes`` runs
    it, so the onnxruntime back-end needs no torchvision, whose import takes about 2 s of every start.

    Example:
        >>> nms(np.array([[0, 0, 10, 10.0], [1, 0, 11, 10], [20, 20, 30, 30]]), np.array([0.9, 0.8, 0.7]), 0.5)
        array([0, 2])
    """
    if not len(boxes):
        return np.zeros(0, np.int64)
    b = np.asarray(boxes, np.float64)
    xywh = np.concatenate([b[:, :2], b[:, 2:] - b[:, :2]], 1)
    kept = cv2.dnn.NMSBoxes(xywh, np.asarray(scores, np.float32), 0.0, float(iou))
    return np.asarray(kept, np.int64).reshape(-1)
