"""The appearance branch (paper Sec. III-D, after HOMATracker): part embeddings and multi-frame posture attention.

Per detection, an RoI-aligned crop of the frame (:func:`crop_boxes`: the box widened by ``context`` around its
centre, resampled bilinearly to ``crop`` x ``crop`` px) goes through a lightweight ResNet18 trunk: the stem and
the stages of torchvision's ResNet18 (``BasicBlock`` x 2 per stage) at reduced widths, trained here from
scratch. ``parts`` learned spatial attention maps (a 1x1 convolution, softmax over the map) pool the trunk's map
into part vectors, each projected to ``dim`` and L2-normalised: E'_1..E'_n of the detection, ``(N, n, d)``.

Across a tracklet's window of T' frames, :func:`posture_attention` pools each part over the frames with weights
from part-to-part similarity: a frame whose part j looks unlike the window's consensus for part j (occluded,
blurred, a loose box, a posture not seen again) counts less. The pooled parts, concatenated, are the tracklet's
appearance E; the association's M_A compares a detection's parts with them (:mod:`sctmot.tracking.similarity`).

Why crops of the frame and not the detector's feature maps: the tracker runs behind every detector of
:mod:`sctmot.detectors` (ONNX and ultralytics models expose no features), a crop at ``crop`` px keeps the detail
of a 10 px UAV that a stride-8 map reduces to one or two cells, and the two stay independent to train (stage 2
freezes the detector). The cost of the other reading is measured by ``sctmot bench appearance``.

L_asso (paper Sec. III-D) is :func:`association_loss`.

Example:
    >>> import numpy as np, torch
    >>> branch = APPEARANCES.build("homa", AppearanceConfig(crop=16, widths=(8, 16), dim=8)).eval()
    >>> image = np.zeros((48, 64, 3), np.uint8)
    >>> branch.embed(image, np.array([[4.0, 4, 20, 20], [30, 10, 34, 13]])).shape
    (2, 4, 8)
    >>> branch.embed(image, np.zeros((0, 4))).shape
    (0, 4, 8)
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import cv2
import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from sctmot.config import check_ranges, from_dict
from sctmot.errors import SctmotError
from sctmot.io.weights import load_weights
from sctmot.models.threads import intra_op_threads
from sctmot.registry import Registry

APPEARANCES: Registry[type[nn.Module]] = Registry("appearance branch")
#: The ``kind`` of appearance weights files (:mod:`sctmot.io.weights`).
KIND = "appearance"


@dataclass
class AppearanceConfig:
    """Every setting of :class:`AppearanceBranch` (preset ``configs/appearance.yaml``).

    Attributes:
        crop: side in px of the RoI-aligned crop each detection is resampled to.
        context: the crop covers the box scaled by this around its centre (a little background for tiny UAVs).
        min_box: boxes are widened to at least this many px per side before cropping (a 3 px box is mostly blur).
        stem_stride: stride of the stem convolution (2 as in ResNet18: a quarter of the trunk's cost).
        widths: channels of the ResNet18 stages kept (two ``BasicBlock`` each; every stage after the first halves
            the map): with ``stem_stride`` 2, ``(16, 32, 64)`` maps a 32 px crop to 4 x 4 x 64.
        parts: n, the number of part-attention maps (part vectors per detection).
        dim: d, the size of each part vector.
        window: T', the frames of a tracklet's window that the posture attention pools (training clips' length).
        posture_temperature: softmax temperature of the posture attention over a window's frames.
        temperature: softmax temperature of P_A in L_asso (cosine similarities over the detections of a frame).
    """

    crop: int = 32
    context: float = 1.3
    min_box: float = 6.0
    stem_stride: int = 2
    widths: tuple[int, ...] = (16, 32, 64)
    parts: int = 4
    dim: int = 32
    window: int = 16
    posture_temperature: float = 0.1
    temperature: float = 0.1

    #: Intervals of the numeric fields (:func:`sctmot.config.check_ranges`; other ints >= 0, floats finite).
    RANGES: ClassVar[dict[str, str]] = {
        "crop": "[8, 1024]",  # the upper bounds keep a typo from exhausting memory
        "context": "(0, inf)",
        "min_box": "[0, inf)",
        "stem_stride": "[1, 64]",
        "widths": "[1, 16384]",
        "parts": "[1, 1024]",
        "dim": "[1, 16384]",
        "window": "[1, 1000]",
        "posture_temperature": "(0, inf)",
        "temperature": "(0, inf)",
    }

    def __post_init__(self) -> None:
        if not self.widths:
            raise SctmotError("appearance config: widths must name at least one stage's channels")
        check_ranges(self, "appearance config", self.RANGES)


@APPEARANCES.register("homa")
class AppearanceBranch(nn.Module):
    """Part embeddings of detections from crops of the frame (see the module docstring).

    Args:
        config: settings (default :class:`AppearanceConfig` ()).

    Attributes:
        threads: torch intra-op threads of :meth:`embed` (default 1, the process's setting restored after; 0:
            leave it): a frame's crops are a small batch, which torch's default pool slows under load.
    """

    def __init__(self, config: AppearanceConfig | None = None) -> None:
        super().__init__()
        self.threads = 1
        self.config = c = config or AppearanceConfig()
        from torchvision.models.resnet import BasicBlock  # here: the onnxruntime back-end runs without torchvision

        w0 = c.widths[0]
        stem = nn.Conv2d(3, w0, 3, c.stem_stride, 1, bias=False)
        layers: list[nn.Module] = [stem, nn.BatchNorm2d(w0), nn.ReLU(inplace=True)]
        cin = w0
        for i, w in enumerate(c.widths):
            stride = 1 if i == 0 else 2
            down = None
            if stride != 1 or cin != w:
                down = nn.Sequential(nn.Conv2d(cin, w, 1, stride, bias=False), nn.BatchNorm2d(w))
            layers += [BasicBlock(cin, w, stride, down), BasicBlock(w, w)]
            cin = w
        self.trunk = nn.Sequential(*layers)
        self.part_maps = nn.Conv2d(cin, c.parts, 1)
        self.part_proj = nn.Parameter(torch.randn(c.parts, cin, c.dim) / cin**0.5)  # one projection per part
        self.register_buffer("mean", torch.tensor([0.45, 0.45, 0.45]).view(1, 3, 1, 1))
        self.register_buffer("std", torch.tensor([0.25, 0.25, 0.25]).view(1, 3, 1, 1))
        self._channels_last = False

    def forward(self, crops: torch.Tensor) -> torch.Tensor:
        """Part vectors ``(N, n, d)`` (unit length) of ``crops`` ``(N, 3, crop, crop)`` in [0, 1] (BGR)."""
        x = (crops - self.mean) / self.std
        if self._channels_last:
            x = x.contiguous(memory_format=torch.channels_last)
        x = self.trunk(x)  # (N, C, h, w)
        att = self.part_maps(x).flatten(2).softmax(-1)  # (N, n, h*w)
        parts = torch.einsum("nph,nch->npc", att, x.flatten(2))  # (N, n, C)
        return F.normalize(torch.einsum("npc,pcd->npd", parts, self.part_proj), dim=-1)  # (N, n, d)

    @torch.no_grad()
    def fuse_for_inference(self) -> AppearanceBranch:
        """Fold every batch norm into its convolution and store the trunk channels-last (eval only; the same
        embeddings to float precision, about a fifth less time on the CPU). Returns ``self``."""
        from torch.nn.utils.fusion import fuse_conv_bn_eval
        from torchvision.models.resnet import BasicBlock

        self.eval()
        mods = list(self.trunk)
        mods[0], mods[1] = fuse_conv_bn_eval(mods[0], mods[1]), nn.Identity()  # the stem
        for m in mods:
            if isinstance(m, BasicBlock):
                m.conv1, m.bn1 = fuse_conv_bn_eval(m.conv1, m.bn1), nn.Identity()
                m.conv2, m.bn2 = fuse_conv_bn_eval(m.conv2, m.bn2), nn.Identity()
                if m.downsample is not None:
                    m.downsample = fuse_conv_bn_eval(m.downsample[0], m.downsample[1])
        self.trunk = nn.Sequential(*mods).to(memory_format=torch.channels_last)
        self._channels_last = True
        return self

    @torch.no_grad()
    def embed(self, image: np.ndarray, boxes: np.ndarray) -> np.ndarray:
        """Part embeddings ``(N, n, d)`` float32 of ``boxes`` ``(N, 4)`` xyxy in the ``(H, W, 3)`` uint8 BGR frame
        ``image`` (what the pipeline hands the tracker as ``embeddings``)."""
        c = self.config
        if len(boxes) == 0:
            return np.zeros((0, c.parts, c.dim), np.float32)
        with intra_op_threads(self.threads):
            return self(crops_tensor(crop_boxes(image, boxes, c))).numpy()


def load_appearance(name_or_path: str | Path, fuse: bool = True) -> AppearanceBranch:
    """The appearance branch of a weights file (a path or a bundled name), in eval mode; ``fuse``: with its batch
    norms folded for inference (:meth:`AppearanceBranch.fuse_for_inference`)."""
    w = load_weights(name_or_path, kinds=(KIND,))
    model = APPEARANCES.build("homa", from_dict(AppearanceConfig, w.config, str(w.path)))
    try:
        model.load_state_dict(w.tensors)
    except RuntimeError as exc:  # a config that builds another network than the tensors
        last = str(exc).strip().splitlines()[-1].strip()
        raise SctmotError(f"{w.path}: weights do not match the appearance model ({last})") from None
    return model.fuse_for_inference() if fuse else model.eval()


def crop_boxes(image: np.ndarray, boxes: np.ndarray, config: AppearanceConfig) -> np.ndarray:
    """``(N, crop, crop, 3)`` uint8 crops of the ``(H, W, 3)`` frame at ``boxes`` ``(N, 4)`` xyxy: each box scaled
    by ``context`` about its centre (each side at least ``min_box``) and resampled bilinearly, pixel centres
    aligned as :func:`torchvision.ops.roi_align` (``aligned=True``) aligns them; outside the frame the border
    pixel repeats. One affine warp per box: a tenth of the cost of converting the whole frame for ``roi_align``."""
    c = config
    b = np.asarray(boxes, np.float64).reshape(-1, 4)
    ctr = (b[:, :2] + b[:, 2:]) / 2
    side = np.maximum((b[:, 2:] - b[:, :2]) * c.context, c.min_box)  # (N, 2)
    out = np.empty((len(b), c.crop, c.crop, 3), np.uint8)
    for i in range(len(b)):
        sx, sy = side[i] / c.crop
        # output pixel (u, v) samples the frame at x0 + (u + 0.5) * sx - 0.5, centres aligned as roi_align's
        x0, y0 = ctr[i] - side[i] / 2
        m = np.array([[sx, 0.0, x0 + 0.5 * sx - 0.5], [0.0, sy, y0 + 0.5 * sy - 0.5]])
        out[i] = cv2.warpAffine(
            image, m, (c.crop, c.crop), flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP, borderMode=cv2.BORDER_REPLICATE
        )
    return out


def crops_tensor(crops: np.ndarray) -> torch.Tensor:
    """``(N, 3, crop, crop)`` float32 in [0, 1] of ``(N, crop, crop, 3)`` uint8 crops (channel order kept)."""
    return torch.from_numpy(np.ascontiguousarray(crops)).permute(0, 3, 1, 2).float().div_(255.0)


def posture_attention(parts: torch.Tensor, valid: torch.Tensor, temperature: float) -> torch.Tensor:
    """Multi-frame posture attention: pool a tracklet window's part vectors over its frames.

    For tracklet k and part j, the consensus ``m_kj`` is the normalised mean of the valid frames' part vectors;
    frame w weighs ``softmax_w(<e_kwj, m_kj> / temperature)`` over the valid frames, and the pooled part is the
    normalised weighted mean. A tracklet with no valid frame pools to zeros.

    Args:
        parts: ``(K, W, n, d)`` unit part vectors over the window.
        valid: ``(K, W)`` bool, frames holding an embedding.
        temperature: softmax temperature.

    Returns:
        ``(K, n, d)`` pooled parts (unit length, or zero).

    Example:
        >>> e = F.normalize(torch.tensor([[[[1.0, 0.0]], [[1.0, 0.1]], [[0.0, 1.0]]]]), dim=-1)  # (1, 3, 1, 2)
        >>> pooled = posture_attention(e, torch.tensor([[True, True, True]]), 0.1)
        >>> bool(pooled[0, 0, 0] > 0.99)  # the odd third frame hardly counts
        True
    """
    v = valid[:, :, None, None].to(parts.dtype)  # (K, W, 1, 1)
    consensus = F.normalize((parts * v).sum(1), dim=-1)  # (K, n, d)
    logits = torch.einsum("kwpd,kpd->kwp", parts, consensus) / temperature  # (K, W, n)
    logits = logits.masked_fill(~valid[:, :, None], float("-inf"))
    weights = torch.nan_to_num(logits.softmax(1))  # (K, W, n); all-invalid tracklets -> 0
    return F.normalize(torch.einsum("kwp,kwpd->kpd", weights, parts), dim=-1)


def association_loss(parts: torch.Tensor, present: torch.Tensor, config: AppearanceConfig) -> tuple[torch.Tensor, int]:
    """L_asso over one clip (paper Sec. III-D): for every tracklet tau_m, part j and frame t of the clip with an
    earlier frame of tau_m, ``-log P_A(i_m, tau_m | t)``, where P_A is the softmax over frame t's detections of
    the part-j cosine similarity (over ``temperature``) to tau_m's part j pooled by :func:`posture_attention` over
    its frames before t, and i_m is tau_m's own detection. Summed over parts, frames and tracklets.

    Args:
        parts: ``(T, N, n, d)`` part vectors of the clip: N slots over T frames, one identity per slot.
        present: ``(T, N)`` bool, slot n detected in frame t (absent slots are not candidates).
        config: temperatures.

    Returns:
        ``(loss sum, number of terms)``; the mean is ``loss / max(terms, 1)``.

    Example:
        >>> _ = torch.manual_seed(0)
        >>> e = F.normalize(torch.randn(1, 3, 2, 4), dim=-1).repeat(4, 1, 1, 1)  # (T, N, n, d)
        >>> p = torch.ones(4, 3, dtype=torch.bool)
        >>> own, n = association_loss(e, p, AppearanceConfig())
        >>> swapped = torch.stack([e[t, torch.roll(torch.arange(3), t)] for t in range(4)])  # ids shuffled per frame
        >>> bool(own < association_loss(swapped, p, AppearanceConfig())[0]), n
        (True, 18)
    """
    t_len, n_slots = present.shape
    loss = parts.new_zeros(())
    terms = 0
    window = parts.transpose(0, 1)  # (N, T, n, d): each slot's track over the clip
    for t in range(1, t_len):
        seen = present[:t].any(0) & present[t]  # tracklets with history that are detected at t
        cand = present[t]
        if not seen.any() or cand.sum() < 1:
            continue
        hist_valid = present[:t].T  # (N, t)
        pooled = posture_attention(window[:, :t], hist_valid, config.posture_temperature)  # (N, n, d)
        sim = torch.einsum("mpd,ipd->pmi", pooled[seen], parts[t, cand]) / config.temperature  # (n, M, C)
        target = torch.cumsum(cand.long(), 0)[seen] - 1  # index of each tracklet's own detection among cands
        logp = sim.log_softmax(-1)  # over frame t's detections
        loss = loss - logp.gather(2, target.view(1, -1, 1).expand(logp.shape[0], -1, 1)).sum()
        terms += int(seen.sum()) * parts.shape[2]
    return loss, terms
