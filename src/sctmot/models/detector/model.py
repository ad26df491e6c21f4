"""The YOLOX-style detector of paper Sec. III-D: CSPDarknet -> PAFPN -> fusion hook -> decoupled head.

Presets use YOLOX's depth/width multipliers, written once in ``sctmot/configs/detector-<name>.yaml`` (``model:``
section): ``nano`` (depthwise), ``tiny`` (the :class:`DetectorConfig` defaults) and ``s`` (the paper's setting at
1088x1088 input).

Example:
    >>> import torch
    >>> model = Detector(DetectorConfig.preset("nano")).eval()
    >>> out = model(torch.zeros(1, 3, 64, 96))
    >>> tuple(out.boxes.shape)  # (8x12 + 4x6 + 2x3) anchors
    (1, 126, 4)
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np
import torch
from torch import nn

from sctmot.config import CONFIG_DIR, check_ranges, from_dict, load_yaml
from sctmot.errors import SctmotError
from sctmot.models.detector.backbone import CSPDarknet
from sctmot.models.detector.blocks import BaseConv
from sctmot.models.detector.head import DecoupledHead, HeadOutput
from sctmot.models.detector.neck import PAFPN
from sctmot.models.detector.postprocess import Detections, Letterbox, postprocess
from sctmot.models.fusion import TrackPriors, build_fusion

# DetectorConfig fields that change only how a trained model is run, not its weights' shapes
INFERENCE_FIELDS = ("input_size", "conf_thresh", "nms_iou", "pre_nms", "max_det")


@dataclass
class DetectorConfig:
    """Architecture and inference settings (defaults: the ``tiny`` preset, 640x384 input).

    Attributes:
        depth, width: YOLOX multipliers; ``depthwise`` uses depthwise-separable 3x3 convs.
        num_classes: 1 (UAV) for the swarm datasets.
        input_size: ``(W, H)`` network input, multiples of 32 (letterboxed).
        fusion: name of the neck->head fusion hook in ``FUSIONS``.
        conf_thresh, nms_iou: paper Sec. IV-B inference settings.
        pre_nms: at most this many highest-scoring candidates enter NMS (bounds its cost on cluttered or noisy
            frames; swarm footage has a few hundred above the 0.01 threshold, noise has every anchor).
        max_det: detections kept per image.
    """

    depth: float = 0.33
    width: float = 0.375
    depthwise: bool = False
    num_classes: int = 1
    input_size: tuple[int, int] = (640, 384)
    strides: tuple[int, int, int] = (8, 16, 32)
    fusion: str = "identity"
    fusion_kwargs: dict = field(default_factory=dict)
    conf_thresh: float = 0.01
    nms_iou: float = 0.1
    pre_nms: int = 1000
    max_det: int = 300

    #: Intervals of the numeric fields (:func:`sctmot.config.check_ranges`; other ints >= 0, floats finite).
    RANGES: ClassVar[dict[str, str]] = {
        "depth": "(0, inf)",
        "width": "(0, inf)",
        "num_classes": "[1, )",
        "input_size": "[32, 16384]",  # as --input (sctmot.io.frames.MAX_SIDE)
        "strides": "[1, )",
        "conf_thresh": "[0, 1]",
        "nms_iou": "[0, 1]",
        "pre_nms": "[1, )",
        "max_det": "[1, )",
    }

    def __post_init__(self) -> None:
        check_ranges(self, "detector config", self.RANGES)
        if any(side % 32 for side in self.input_size):  # the forward pass refuses it, frames into a run
            raise SctmotError(f"detector config: input_size = {list(self.input_size)} must be multiples of 32")

    @classmethod
    def preset(cls, name: str, **overrides) -> DetectorConfig:
        """The ``model:`` section of ``configs/detector-<name>.yaml`` (nano, tiny, s) with ``overrides``."""
        path = CONFIG_DIR / f"detector-{name}.yaml"
        if not path.is_file():
            known = sorted(p.stem.removeprefix("detector-") for p in CONFIG_DIR.glob("detector-*.yaml"))
            raise SctmotError(f"unknown detector preset {name!r}; known: {known}")
        return replace(from_dict(cls, load_yaml(path).get("model", {}), str(path)), **overrides)


class Detector(nn.Module):
    """Anchor-free detector with an optional fusion module between neck and head.

    ``forward(images, priors=None)`` takes ``(B, 3, H, W)`` float images in ``[0, 255]`` (RGB)
    and returns a :class:`HeadOutput`; :meth:`detect` runs letterbox + post-processing on
    numpy frames and returns boxes in original-image pixels.
    """

    def __init__(self, cfg: DetectorConfig | None = None) -> None:
        super().__init__()
        self.cfg = cfg = cfg or DetectorConfig()
        self.backbone = CSPDarknet(cfg.depth, cfg.width, cfg.depthwise)
        chans = self.backbone.out_channels
        self.neck = PAFPN(cfg.depth, chans, cfg.depthwise)
        self.fusion = build_fusion(cfg.fusion, chans, tuple(cfg.strides), **cfg.fusion_kwargs)
        self.head = DecoupledHead(cfg.num_classes, chans, cfg.width, cfg.depthwise)

    def features(self, images: torch.Tensor) -> list[torch.Tensor]:
        """Neck output ``F_t``: ``[(B, C_l, H/s_l, W/s_l)]`` for the three strides."""
        return self.neck(self.backbone(images / 255.0))

    def forward(self, images: torch.Tensor, priors: TrackPriors | None = None) -> HeadOutput:
        h, w = images.shape[-2:]
        if h % 32 or w % 32:
            raise SctmotError(f"detector input must be a multiple of 32 pixels, got {w}x{h}")
        feats = self.fusion(self.features(images), priors)  # same shapes as the neck output
        return self.head(feats, tuple(self.cfg.strides))

    def fuse_for_inference(self) -> Detector:
        """Fold every BatchNorm into its conv (eval mode only; irreversible) and use channels_last."""
        self.eval()
        for m in self.modules():
            if isinstance(m, BaseConv):
                m.fuse_bn()
        return self.to(memory_format=torch.channels_last)

    @torch.no_grad()
    def detect_batch(self, images: torch.Tensor, priors: TrackPriors | None = None) -> list[Detections]:
        """Detections in input-canvas pixels for a ``(B, 3, H, W)`` batch."""
        c = self.cfg
        return postprocess(self(images, priors), c.conf_thresh, c.nms_iou, c.max_det, c.pre_nms)

    @torch.no_grad()
    def detect(self, frames: list[np.ndarray] | np.ndarray, priors: TrackPriors | None = None) -> list[Detections]:
        """Letterbox ``(H, W, 3)`` BGR uint8 frames (cv2 order), detect, and map boxes back to each frame.

        Returns one :class:`Detections` per frame (torch tensors: boxes ``(N, 4)`` xyxy in the frame's pixels,
        scores, classes) holding every box the model keeps: score >= ``cfg.conf_thresh`` (0.01, the paper's),
        after NMS. The pipeline and ``sctmot detect`` drop boxes below ``min_score`` (0.05) before tracking;
        :class:`sctmot.detectors.SctmotDetector` gives the same boxes as NumPy float64 arrays.
        """
        frames = [frames] if isinstance(frames, np.ndarray) else list(frames)
        boxes = [Letterbox.fit((f.shape[1], f.shape[0]), tuple(self.cfg.input_size)) for f in frames]
        batch = torch.from_numpy(np.stack([lb.apply(f)[..., ::-1] for lb, f in zip(boxes, frames, strict=True)]))
        device = next(self.parameters()).device
        x = batch.permute(0, 3, 1, 2).float().to(device)  # (B,3,H,W) RGB
        if device.type == "cpu":
            x = x.contiguous(memory_format=torch.channels_last)
        dets = self.detect_batch(x, priors)
        out = []
        for lb, d in zip(boxes, dets, strict=True):
            xyxy = torch.from_numpy(lb.to_original(d.boxes.cpu().numpy())).float()
            out.append(Detections(xyxy, d.scores.cpu(), d.classes.cpu()))
        return out
