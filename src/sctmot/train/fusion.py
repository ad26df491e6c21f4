"""Stage 3 (paper Sec. III-C, IV-B): training the detector's fusion hook (TG-STFF) on clips of T + 1 frames.

The paper trains TG-STFF end to end with the detector's own loss (no extra term). This CPU schedule starts from a
trained detector and trains the fusion module, by default with the backbone, neck and head frozen
(``train_head`` also trains the head): the frozen neck maps of every annotated frame are computed once, and the
RoI features of every gt box on them (Eq. 12) are cached, so a step costs one backbone pass (no gradient) plus the
fusion and the head. Priors of frame t come from the gt: every identity with gt boxes in all of frames t-T .. t-1
and in t is a tracklet, its history the cached RoI features of those T frames, and each tracklet is dropped with
``drop`` (the fusion must not rely on every UAV having a prior). Its predicted centre is, per clip, one of:

- the gt centre at t moved by detector-like noise (``noise`` of the box size, a log-normal size change);
- with probability ``forecast_share``, the tracker's own forecast: ``predictor`` (SMTP by default) run on the
  swarm's T gt centres before t, each jittered by the same detector-like noise, with the box size of t-1 (what the
  online pipeline hands the fusion: the tracker's forecast for the frame about to be detected).

``ghosts`` adds priors that point at no UAV (what the online tracker hands over for a tracklet coasting after its
UAV has gone, or for a false track): for each kept tracklet with that probability, a copy of its history and size
at a random place of the image at least two box sizes from every gt centre. Without them every training prior
marks a UAV, and the fusion learns to fire wherever one points. Images are letterboxed to the detector's input (no
crop or flip: the history features come from the unaugmented frames).

The loss is L_det (:class:`~sctmot.models.detector.loss.DetectionLoss`) of frame t through the fused maps. The
validation figure is that loss on a fixed draw of validation clips, with the unfused loss on the same clips as
the reference (logged at epoch 0); the best epoch is written as a detector weights file whose config names the
fusion (``load_detector`` then rebuilds it and the pipeline feeds it online), a checkpoint after every epoch.
A step whose loss or gradient is not finite is skipped (the weights stay as they were) and counted in the epoch's
log line: PyTorch's default CPU attention kernel (TG-STFF now trains on the math kernel) once returned a NaN
gradient for Eq. 15 on finite inputs, and one such step turned every weight to NaN. :data:`MAX_SKIPPED_STEPS` of
them in a row stop the run with an error (it diverged; the checkpoint holds the last epoch).

Example (a few steps on a tiny rendered clip, untrained nano detector):
    >>> import tempfile, pathlib
    >>> from sctmot.sim import simulate_dataset
    >>> from sctmot.io.mot import discover_sequences
    >>> from sctmot.models.detector import Detector, DetectorConfig, save_detector
    >>> root = pathlib.Path(tempfile.mkdtemp())
    >>> _ = simulate_dataset(root, "mini", seed=3, sequences=1, frames=12)
    >>> save_detector(Detector(DetectorConfig.preset("nano", input_size=(128, 96))), root / "d.safetensors")
    >>> cfg = TrainFusionConfig(detector=str(root / "d.safetensors"), history=2, epochs=1, steps_per_epoch=2,
    ...                         val_clips=2, forecast_share=0.0)  # SMTP forecasts need T = 8
    >>> summary = train_fusion(discover_sequences(root), root / "f.safetensors", cfg, progress=False, log=None)
    >>> summary["epochs"], summary["best_val_loss"] > 0
    (1, True)
"""

from __future__ import annotations

import inspect
import math
import time
import warnings
from collections.abc import Callable
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar

import cv2
import numpy as np
import torch

from sctmot.config import check_ranges, load_config, to_dict, with_overrides
from sctmot.errors import SctmotError
from sctmot.io.atomic import atomic_path
from sctmot.io.mot import Sequence
from sctmot.models.detector import Letterbox
from sctmot.models.detector.assign import SimOTAAssigner
from sctmot.models.detector.loss import DetectionLoss
from sctmot.models.detector.weights import load_detector, save_detector
from sctmot.models.fusion import FUSIONS, TrackPriors, check_fusion_kwargs
from sctmot.models.fusion.tgstff import roi_features
from sctmot.motion import MotionPredictor, build_predictor
from sctmot.train.engine import (
    MAX_BATCH,
    MAX_EPOCHS,
    MAX_MINUTES,
    MAX_STEPS,
    apply_epoch_checkpoint,
    checkpoint_path,
    read_epoch_checkpoint,
    save_epoch_checkpoint,
    warmup_cosine,
)


@dataclass
class TrainFusionConfig:
    """Hyperparameters of ``sctmot train fusion`` (recipe ``configs/train-fusion.yaml``).

    Attributes:
        detector: the trained detector to start from (bundled name or path).
        fusion: the fusion module trained (``FUSIONS`` name; ``identity`` with ``train_head`` fine-tunes the head
            alone on the same clips: the control of a fusion ablation).
        fusion_kwargs: its settings (``history`` is set from ``history``).
        history: T, frames of RoI features per tracklet.
        train_head: also train the detection head (the backbone and neck stay frozen).
        head_lr: the head's learning rate with ``train_head`` (``None``: ``lr``); a trained head drifts at the
            fusion's rate.
        epochs, steps_per_epoch, batch_size: optimiser steps of ``batch_size`` clips.
        lr, weight_decay, warmup_steps, grad_clip: AdamW settings (warm-up then cosine decay).
        noise: std of the prior's centre noise as a fraction of ``sqrt(w h)`` (and of the log-size noise).
        drop: probability that a tracklet gets no prior.
        forecast_share: share of clips whose priors are ``predictor``'s forecasts from the noisy gt history.
        predictor: the motion predictor of those forecasts (``PREDICTORS`` name; its T must equal ``history``).
        ghosts: probability per kept tracklet of one more prior at a place with no UAV.
        reg_weight: lambda of L_det (the detector's).
        val_clips: validation clips (a fixed draw).
        cache_dir: where the frozen neck's RoI features of the gt boxes are kept between runs (``""``: not kept);
            a file made with other detector weights or input size is recomputed.
        max_minutes: stop after this many minutes (0: none).
        threads: torch CPU threads (0: the process's setting).
        seed: seed of the draws.
    """

    detector: str = "detector-nano-synthswarm"
    fusion: str = "tgstff"
    fusion_kwargs: dict[str, Any] = field(default_factory=dict)
    history: int = 8
    train_head: bool = True
    head_lr: float | None = 5e-5
    epochs: int = 8
    steps_per_epoch: int = 300
    batch_size: int = 2
    lr: float = 1e-3
    weight_decay: float = 1e-4
    warmup_steps: int = 50
    grad_clip: float = 10.0
    noise: float = 0.1
    drop: float = 0.2
    forecast_share: float = 0.5
    predictor: str = "smtp"
    ghosts: float = 0.1
    reg_weight: float = 5.0
    val_clips: int = 60
    cache_dir: str = ""
    max_minutes: float = 0.0
    threads: int = 0
    seed: int = 0

    #: Intervals of the numeric fields (:func:`sctmot.config.check_ranges`; other floats finite, ints >= 0).
    RANGES: ClassVar[dict[str, str]] = {
        "threads": "[0, 1024]",  # torch intra-op threads (0: torch's default), as --threads
        "history": "[1, 1000]",  # T, bounded as the tracker's window (MAX_WINDOW)
        "head_lr": "(0, 10]",  # above 10 is a typo (and 1e308 overflows float32)
        "epochs": f"[1, {MAX_EPOCHS}]",
        "steps_per_epoch": f"[1, {MAX_STEPS}]",
        "batch_size": f"[1, {MAX_BATCH}]",
        "lr": "(0, 10]",  # above 10 is a typo (and 1e308 overflows float32)
        "weight_decay": "[0, inf)",
        "grad_clip": "(0, inf]",  # inf: the norm measured, not clipped
        "noise": "[0, inf)",
        "drop": "[0, 1]",
        "forecast_share": "[0, 1]",
        "ghosts": "[0, 1]",
        "reg_weight": "[0, 1000]",
        "val_clips": f"[1, {MAX_BATCH}]",
        "max_minutes": f"[0, {MAX_MINUTES}]",
        "seed": "[0, 4294967295]",  # numpy's seed range (2**64 overflowed)
    }

    def __post_init__(self) -> None:
        check_ranges(self, "train fusion config", self.RANGES)
        check_fusion_kwargs(self.fusion, self.fusion_kwargs)


#: Non-finite steps in a row after which :func:`train_fusion` stops with an error (fewer are skipped).
MAX_SKIPPED_STEPS = 20


def recipe_config(recipe: str | Path | None, fields: dict[str, Any] | None = None) -> TrainFusionConfig:
    """A :class:`TrainFusionConfig` from a recipe (YAML path or bundled name), then typed ``fields``."""
    return with_overrides(load_config(TrainFusionConfig, recipe), dict(fields or {}), "train fusion options")


@dataclass
class ClipFrames:
    """One sequence's frames for stage 3: gt boxes per frame (input pixels, xyxy), ids, and the RoI features of
    every gt box on its frame's frozen neck maps (Eq. 12), one ``(K_f, C_l)`` tensor per level."""

    seq: Sequence
    letterbox: Letterbox
    boxes: dict[int, np.ndarray]
    ids: dict[int, np.ndarray]
    rois: dict[int, list[torch.Tensor]]


def _image(seq: Sequence, frame: int, lb: Letterbox) -> torch.Tensor:
    img = cv2.imread(str(seq.image_path(frame)), cv2.IMREAD_COLOR)
    if img is None:
        raise SctmotError(f"{seq.image_path(frame)}: cannot read image")
    return torch.from_numpy(np.ascontiguousarray(lb.apply(img)[..., ::-1])).permute(2, 0, 1)[None].float()


@torch.no_grad()
def cache_sequence(detector: torch.nn.Module, seq: Sequence) -> ClipFrames:
    """:class:`ClipFrames` of ``seq``: one frozen backbone + neck pass per annotated frame."""
    cfg = detector.cfg
    lb = Letterbox.fit((seq.info.im_width, seq.info.im_height), tuple(cfg.input_size))
    gt = seq.load_gt()
    boxes, ids, rois = {}, {}, {}
    for f in np.unique(gt.frame.astype(int)).tolist():
        sel = gt.at_frame(f)
        sel = sel.select((sel.score != 0) & ((sel.cls == 1) | (sel.cls == -1)))  # the rows gt_xyxy scores
        if not len(sel):
            continue
        xyxy = lb.to_input(sel.xyxy)
        feats = detector.features(_image(seq, f, lb))
        b = torch.as_tensor(xyxy, dtype=torch.float32)
        boxes[f], ids[f] = xyxy, sel.ids.astype(np.int64)
        rois[f] = [roi_features(x, [b], s) for x, s in zip(feats, cfg.strides, strict=True)]
    return ClipFrames(seq, lb, boxes, ids, rois)


def cached_sequence(detector: torch.nn.Module, seq: Sequence, cache_dir: str | Path | None, key: str) -> ClipFrames:
    """:func:`cache_sequence`, read from / written to ``cache_dir/<seq>.safetensors`` when given (the file records
    ``key``, the detector weights and input size it was computed with; another key recomputes it, and so does a
    file that cannot be read, with a warning)."""
    from safetensors.torch import save_file

    if not cache_dir:
        return cache_sequence(detector, seq)
    path = Path(cache_dir) / f"{seq.name}.safetensors"
    lb = Letterbox.fit((seq.info.im_width, seq.info.im_height), tuple(detector.cfg.input_size))
    cached = _read_cached(path, key, seq, lb, len(detector.cfg.strides)) if path.is_file() else None
    if cached is not None:
        return cached
    c = cache_sequence(detector, seq)
    tensors = {f"b/{g}": torch.as_tensor(b, dtype=torch.float64) for g, b in c.boxes.items()}  # exactly as computed
    tensors |= {f"i/{g}": torch.as_tensor(i) for g, i in c.ids.items()}
    tensors |= {f"r{lv}/{g}": r.contiguous() for g, rs in c.rois.items() for lv, r in enumerate(rs)}
    with atomic_path(path) as tmp:  # a kill never leaves half a file
        save_file(tensors, str(tmp), metadata={"key": key})
    return c


def _read_cached(path: Path, key: str, seq: Sequence, lb: Letterbox, levels: int) -> ClipFrames | None:
    """The :class:`ClipFrames` cached in ``path`` when it was computed with ``key``; ``None`` when it was not, or
    when the file cannot be read (cut short, or not a cache file: a warning says it is computed again)."""
    from safetensors import safe_open

    try:
        with safe_open(str(path), "pt") as f:
            if (f.metadata() or {}).get("key") != key:
                return None
            t = {k: f.get_tensor(k) for k in f.keys()}  # noqa: SIM118 (safe_open has no iterator)
        frames = sorted({int(k.split("/")[1]) for k in t})
        return ClipFrames(seq, lb, {g: t[f"b/{g}"].numpy() for g in frames}, {g: t[f"i/{g}"].numpy() for g in frames},
                          {g: [t[f"r{lv}/{g}"] for lv in range(levels)] for g in frames})  # fmt: skip
    except Exception as exc:  # safetensors' own error types, a key or frame number of another layout
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        warnings.warn(f"{path}: unreadable fusion cache file ({first}); computed again and replaced", stacklevel=2)
        return None


def clip_starts(clips: list[ClipFrames], history: int) -> list[tuple[int, int]]:
    """Every ``(sequence index, frame t)`` with an identity in all of frames t-T .. t."""
    out = []
    for i, c in enumerate(clips):
        for t in sorted(c.ids):
            frames = range(t - history, t + 1)
            if all(f in c.ids for f in frames):
                common = set(c.ids[t].tolist())
                for f in frames:
                    common &= set(c.ids[f].tolist())
                if common:
                    out.append((i, t))
    return out


def clip_priors(
    c: ClipFrames,
    t: int,
    cfg: TrainFusionConfig,
    rng: np.random.Generator,
    strides: tuple[int, ...],
    forecaster: MotionPredictor | None = None,
) -> tuple[TrackPriors, torch.Tensor]:
    """Frame t's priors (tracklets = ids seen in all of t-T .. t, a random share dropped; centres and sizes as the
    module docstring says, ghosts added) and its gt boxes ``(G, 4)`` cx, cy, w, h in input pixels.

    ``forecaster`` is used for a clip with probability ``cfg.forecast_share`` (no draw is made when that is 0, so
    the gt-only draws do not depend on it)."""
    history, noise = cfg.history, cfg.noise
    common = set(c.ids[t].tolist())
    for f in range(t - history, t):
        common &= set(c.ids[f].tolist())
    swarm = sorted(common)
    kept = np.array([rng.random() >= cfg.drop for _ in swarm], bool)
    keep = [i for i, k in zip(swarm, kept, strict=True) if k]
    n = len(keep)
    if forecaster is not None and cfg.forecast_share > 0 and rng.random() < cfg.forecast_share:
        centre, wh = _forecast(c, t, swarm, history, noise, rng, forecaster)
        centre, wh = centre[kept], wh[kept]
    else:
        now = {int(i): k for k, i in enumerate(c.ids[t].tolist())}
        xyxy = c.boxes[t][[now[i] for i in keep]].reshape(n, 4)
        wh = xyxy[:, 2:] - xyxy[:, :2]
        centre = (xyxy[:, :2] + xyxy[:, 2:]) / 2 + rng.normal(0, noise, (n, 2)) * _scale(wh)
        wh = wh * np.exp(rng.normal(0, noise, (n, 2)))
    rows = list(range(n))  # the history each prior carries: its own, or a ghost's source
    if cfg.ghosts > 0 and n:
        g = c.boxes[t]
        spots = _ghost_spots(rng.binomial(1, cfg.ghosts, n).astype(bool), wh, (g[:, :2] + g[:, 2:]) / 2, c, rng)
        rows += [k for k, _ in spots]
        centre = np.concatenate([centre, np.array([p for _, p in spots]).reshape(-1, 2)])
        wh = np.concatenate([wh, wh[[k for k, _ in spots]].reshape(-1, 2)])
    hist = []
    for level in range(len(c.rois[t])):
        frames = []
        for f in range(t - history, t):
            pos = {int(i): k for k, i in enumerate(c.ids[f].tolist())}
            own = c.rois[f][level][[pos[i] for i in keep]]  # (n, C_l)
            frames.append(own[rows])
        hist.append(torch.stack(frames, 1)[None])  # (1, N, T, C_l)
    m = len(rows)
    pri = TrackPriors(torch.tensor(centre, dtype=torch.float32).reshape(1, m, 2),
                      torch.tensor(wh, dtype=torch.float32).reshape(1, m, 2),
                      torch.ones(1, m, dtype=torch.bool), hist, strides)  # fmt: skip
    g = c.boxes[t]
    gt = torch.tensor(np.concatenate([(g[:, :2] + g[:, 2:]) / 2, g[:, 2:] - g[:, :2]], 1), dtype=torch.float32)
    return pri, gt


def _scale(wh: np.ndarray) -> np.ndarray:
    """``sqrt(w h)`` per box, ``(..., 2)`` -> ``(..., 1)``: the unit of the detector-like noise."""
    return np.sqrt(np.prod(np.maximum(wh, 1e-6), -1, keepdims=True))


def _forecast(
    c: ClipFrames, t: int, swarm: list[int], history: int, noise: float, rng: np.random.Generator,
    forecaster: MotionPredictor,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Centres ``(N, 2)`` forecast for frame t by ``forecaster`` from the swarm's jittered gt centres of t-T .. t-1,
    and the sizes of t-1 (log-normal noise), input pixels. The forecast runs in image pixels, as in the tracker."""
    lb, n = c.letterbox, len(swarm)
    boxes = []  # per frame t-T .. t-1: (N, 4) xyxy
    for f in range(t - history, t):
        pos = {int(i): k for k, i in enumerate(c.ids[f].tolist())}
        boxes.append(c.boxes[f][[pos[i] for i in swarm]].reshape(n, 4))
    xyxy = np.stack(boxes, 1)  # (N, T, 4)
    wh = xyxy[..., 2:] - xyxy[..., :2]
    past = (xyxy[..., :2] + xyxy[..., 2:]) / 2 + rng.normal(0, noise, (n, history, 2)) * _scale(wh)
    wh = wh[:, -1]  # frame t-1's sizes
    pad = np.asarray(lb.pad, np.float64)
    image = ((past - pad) / lb.scale)[None]  # (1, N, T, 2) image pixels
    size = (c.seq.info.im_width, c.seq.info.im_height)
    ahead = forecaster.predict(image, np.ones((1, n), bool), size)[0, :, 0]  # (N, 2): frame t
    return ahead * lb.scale + pad, wh * np.exp(rng.normal(0, noise, (n, 2)))


def _ghost_spots(
    chosen: np.ndarray, wh: np.ndarray, gt_centres: np.ndarray, c: ClipFrames, rng: np.random.Generator
) -> list[tuple[int, np.ndarray]]:
    """For each ``chosen`` prior ``k``, a place ``(x, y)`` (input pixels, inside the letterboxed image) at least two
    of its box sizes from every gt centre: ``(k, place)`` pairs (a prior whose 20 draws all land near a UAV gets
    none)."""
    lb = c.letterbox
    lo = np.asarray(lb.pad, np.float64)
    hi = lo + np.array([c.seq.info.im_width, c.seq.info.im_height]) * lb.scale
    out = []
    for k in np.flatnonzero(chosen).tolist():
        reach = 2 * float(_scale(wh[k])[0])
        for _ in range(20):
            p = rng.uniform(lo, hi)
            if not len(gt_centres) or np.min(np.hypot(*(gt_centres - p).T)) >= reach:
                out.append((k, p))
                break
    return out


def train_fusion(
    train_seqs: SequenceABC[Sequence],
    out: str | Path,
    cfg: TrainFusionConfig | None = None,
    val_seqs: SequenceABC[Sequence] | None = None,
    resume: bool = False,
    progress: bool = True,
    extra: dict[str, Any] | None = None,
    log: Callable[[str], None] | None = print,
) -> dict[str, Any]:
    """Stage 3: train the fusion hook of ``cfg.detector`` on gt clips of ``train_seqs``; write the best epoch.

    Returns:
        ``epochs``, ``best_epoch``, ``best_val_loss``, ``unfused_val_loss`` and the per-epoch ``history``.
    """
    from tqdm import tqdm

    cfg = cfg or TrainFusionConfig()
    say = log or (lambda _msg: None)
    if cfg.threads:
        torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    takes_history = "history" in inspect.signature(FUSIONS.get(cfg.fusion)).parameters
    kwargs = {**cfg.fusion_kwargs, **({"history": cfg.history} if takes_history else {})}
    det = load_detector(cfg.detector, fusion=cfg.fusion, fusion_kwargs=kwargs)
    forecaster = None
    if cfg.forecast_share > 0:
        forecaster = build_predictor(cfg.predictor)
        if forecaster.fixed_history and forecaster.history != cfg.history:
            raise SctmotError(f"train fusion: predictor {cfg.predictor!r} reads T = {forecaster.history} frames, "
                              f"history is {cfg.history}")  # fmt: skip
    out = Path(out)
    ckpt = checkpoint_path(out)
    found = read_epoch_checkpoint(ckpt, {"detector": det}, "fusion") if resume else None  # before caching
    strides = tuple(det.cfg.strides)
    for name, p in det.named_parameters():
        p.requires_grad_(name.startswith("fusion.") or (cfg.train_head and name.startswith("head.")))
    det.eval()  # frozen batch norms; the fusion has none
    if not any(p.requires_grad for p in det.parameters()):
        raise SctmotError(f"train fusion: the {cfg.fusion!r} fusion has no weights; add --train-head")
    key = f"v2|{cfg.detector}|{tuple(det.cfg.input_size)}"  # v2: boxes stored in float64

    def cache(seqs: SequenceABC[Sequence], desc: str) -> list[ClipFrames]:
        return [cached_sequence(det, s, cfg.cache_dir, key) for s in tqdm(seqs, desc, disable=not progress)]

    need = f"no clip of T + 1 = {cfg.history + 1} frames with a common identity"
    clips = cache(train_seqs, "cache train")
    starts = clip_starts(clips, cfg.history)
    if not starts:
        raise SctmotError(f"{need} to train on")
    val = clips if val_seqs is None else cache(val_seqs, "cache val")
    val_starts = starts if val_seqs is None else clip_starts(val, cfg.history)
    if not val_starts:  # the --val roots are the ones to mend, not the training data
        raise SctmotError(f"{need} in the validation sequences (--val)")
    vrng = np.random.default_rng(cfg.seed + 1_000_003)
    val_draw = [val_starts[int(i)] for i in vrng.integers(len(val_starts), size=cfg.val_clips)]
    say(f"train: {len(clips)} sequences, {len(starts)} clips; val: {len(val)} sequences, {len(val_draw)} clips")
    loss_fn = DetectionLoss(cfg.reg_weight, SimOTAAssigner())
    fusion = [p for n, p in det.named_parameters() if p.requires_grad and not n.startswith("head.")]
    head = [p for n, p in det.named_parameters() if p.requires_grad and n.startswith("head.")]
    params = [p for p in det.parameters() if p.requires_grad]  # clipped together, in the model's order
    groups = [{"params": fusion}, {"params": head, "lr": cfg.lr if cfg.head_lr is None else cfg.head_lr}]
    opt = torch.optim.AdamW([g for g in groups if g["params"]], lr=cfg.lr, weight_decay=cfg.weight_decay)
    total = cfg.epochs * cfg.steps_per_epoch
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda it: warmup_cosine(it, total, cfg.warmup_steps))
    state: dict[str, Any] = {"epoch": 0, "best": math.inf, "best_epoch": 0, "history": []}
    if found is not None:
        state = apply_epoch_checkpoint(found, ckpt, opt, sched)
        say(f"resumed from {ckpt} at epoch {state['epoch']}")

    def clip_loss(c: ClipFrames, t: int, rng: np.random.Generator, fused: bool = True) -> torch.Tensor:
        pri, gt = clip_priors(c, t, cfg, rng, strides, forecaster)
        with torch.no_grad():
            feats = det.features(_image(c.seq, t, c.letterbox))
        maps = det.fusion(feats, pri) if fused else feats
        return loss_fn(det.head(maps, strides), [gt], [torch.zeros(len(gt), dtype=torch.long)])["total"]

    def validate(fused: bool) -> float:
        rng = np.random.default_rng(cfg.seed + 17)
        with torch.no_grad():
            return float(np.mean([float(clip_loss(val[i], t, rng, fused)) for i, t in val_draw]))

    if "unfused" not in state:
        state["unfused"] = validate(False)
        say(f"epoch 0: val L_det unfused {state['unfused']:.4f}")
    start = time.monotonic()
    while state["epoch"] < cfg.epochs:
        rng = np.random.default_rng(cfg.seed + 7919 * (state["epoch"] + 1))
        run = math.nan
        bar = tqdm(range(cfg.steps_per_epoch), desc=f"epoch {state['epoch'] + 1}", disable=not progress)
        skipped = streak = 0
        for step in bar:
            picks = [starts[int(i)] for i in rng.integers(len(starts), size=cfg.batch_size)]
            loss = sum(clip_loss(clips[i], t, rng) for i, t in picks) / cfg.batch_size
            opt.zero_grad(set_to_none=True)
            loss.backward()
            norm = torch.nn.utils.clip_grad_norm_(params, cfg.grad_clip)
            if torch.isfinite(loss) and torch.isfinite(norm):
                opt.step()
                streak = 0
                run = loss.item() if math.isnan(run) else 0.95 * run + 0.05 * loss.item()
            else:  # a non-finite gradient would turn every weight to NaN: leave them as they are
                skipped, streak = skipped + 1, streak + 1
                if streak >= MAX_SKIPPED_STEPS:
                    raise SctmotError(
                        f"train fusion: {streak} steps in a row had a non-finite loss or gradient (epoch "
                        f"{state['epoch'] + 1}, step {step + 1}): the run diverged; {ckpt} holds the last epoch "
                        "(lower --lr or --head-lr, then --resume)"
                    )
            with warnings.catch_warnings():  # the schedule counts steps, skipped ones too: torch's order note is moot
                warnings.filterwarnings("ignore", r"Detected call of `lr_scheduler\.step\(\)` before", UserWarning)
                sched.step()
            bar.set_postfix(l_det=f"{run:.4f}")
        v = validate(True)
        state["epoch"] += 1
        state["history"].append({"epoch": state["epoch"], "train_loss": run, "val_loss": v, "skipped": skipped})
        improved = v < state["best"]
        if improved:
            state.update(best=v, best_epoch=state["epoch"])
            info = {**(extra or {}), "epoch": state["epoch"], "val_loss": v, "unfused_val_loss": state["unfused"],
                    "train_config": to_dict(cfg)}  # fmt: skip
            save_detector(det, out, info)
        note = f"  ({skipped} step(s) skipped: non-finite loss or gradient)" if skipped else ""
        say(f"epoch {state['epoch']}: train L_det {run:.4f}  val L_det {v:.4f} (unfused {state['unfused']:.4f})"
            f"{'  *' if improved else ''}{note}")  # fmt: skip
        save_epoch_checkpoint(ckpt, {"detector": det}, opt, sched, state, "fusion")
        if cfg.max_minutes and (time.monotonic() - start) / 60 > cfg.max_minutes:
            say(f"stopping: time budget of {cfg.max_minutes} min reached")
            break
    return {"epochs": state["epoch"], "best_epoch": state["best_epoch"], "best_val_loss": state["best"],
            "unfused_val_loss": state["unfused"], "history": state["history"]}  # fmt: skip


__all__ = ["ClipFrames", "TrainFusionConfig", "cache_sequence", "clip_priors", "recipe_config", "train_fusion"]
