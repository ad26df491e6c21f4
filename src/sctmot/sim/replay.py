"""Replay renderer: draw the trajectories of an existing MOT gt (e.g. real UAVSwarm) into synthetic video.

Every gt row becomes a UAV sprite that fills its box exactly (the sprite is drawn at its posture
and its visible extent is resampled to the box), so the output's ``gt/gt.txt`` is a byte copy of
the input gt: same frames, image size, boxes, ids and visibility. The posture comes from the
trajectory: image-plane velocity and acceleration of the (smoothed) box centre, read as motion in
a plane facing the camera, drive :func:`~sctmot.sim.sprites.body_axes`, so a UAV that accelerates
to the right leans to the right. The camera is still (the recorded boxes already contain the real
camera's motion); backgrounds, distractors, noise and JPEG follow the ``synthswarm`` defaults,
without foreground clouds (they would contradict the recorded visibility).

Example:
    >>> import tempfile, numpy as np
    >>> from pathlib import Path
    >>> from sctmot.io import MotTable, SeqInfo, write_gt, write_seqinfo
    >>> root = Path(tempfile.mkdtemp()); seq = root / "S1"
    >>> write_gt(MotTable.from_arrays([1, 2], [1, 1], [[10, 10, 12, 8], [12, 10, 12, 8]]), seq / "gt" / "gt.txt")
    >>> write_seqinfo(SeqInfo("S1", 2, 64, 48), seq / "seqinfo.ini")
    >>> out = replay_dataset(root, Path(tempfile.mkdtemp()))
    >>> (out[0] / "gt" / "gt.txt").read_text() == (seq / "gt" / "gt.txt").read_text()
    True
"""

from __future__ import annotations

import shutil
from dataclasses import dataclass, field, replace
from pathlib import Path

import cv2
import numpy as np
from scipy.ndimage import gaussian_filter1d
from tqdm import tqdm

from sctmot.errors import SctmotError
from sctmot.io import MotTable, SeqInfo, Sequence, discover_sequences, write_seqinfo
from sctmot.io.splits import select_split
from sctmot.sim.background import BackgroundConfig, make_background
from sctmot.sim.presets import sequence_rng
from sctmot.sim.render import composite_sprite
from sctmot.sim.scene import Distractors, make_distractors, make_noise_bank
from sctmot.sim.sprites import (
    ALPHA_VISIBLE,
    Sprite,
    SpriteModel,
    body_axes,
    make_model,
    render_sprite,
)
from sctmot.sim.writer import clear_frames


@dataclass
class ReplayConfig:
    """Replay drawing parameters.

    Attributes:
        background: background drawing (foreground clouds are always off).
        smooth: frames of the centre smoothing window (real gt holds boxes for a few frames).
        types: UAV types drawn per track (repeat to weight; UAVSwarm's swarms are multirotors).
        view_elevations: candidate angles (rad) at which the camera sees a track's rotor plane; each track
            gets the one whose rendered aspect ratio is closest to its median box aspect, so the
            per-frame resampling to the box stays a mild stretch.
        noise_sigma: inclusive range of sensor noise.
        jpeg_quality: inclusive range of JPEG quality.
        birds: inclusive range of bird distractors.
        specks: inclusive range of speck distractors.
    """

    background: BackgroundConfig = field(default_factory=lambda: BackgroundConfig(fg_cloud_prob=0.0))
    smooth: int = 7
    view_elevations: tuple[float, ...] = (0.0, 0.15, 0.3, 0.45, 0.6, 0.8, 1.0, 1.25)
    types: tuple[str, ...] = ("quadrotor", "quadrotor", "quadrotor", "hexarotor")
    noise_sigma: tuple[float, float] = (1.0, 4.0)
    jpeg_quality: tuple[int, int] = (80, 95)
    birds: tuple[int, int] = (0, 3)
    specks: tuple[int, int] = (0, 6)


def track_motion(table: MotTable, uid: int, n_frames: int, fps: float, smooth: int) -> tuple[np.ndarray, np.ndarray]:
    """Per-frame image velocity and acceleration (px/s, px/s^2) of track ``uid``'s smoothed centre.

    Real gt often holds a box for several frames (annotation steps). Each run of identical centres
    becomes one keyframe at the run's middle frame; the keyframes are interpolated linearly over every
    frame and smoothed with a Gaussian (sigma ``smooth / 3`` frames), so the steps do not turn into
    posture jitter.

    Returns:
        ``vel``, ``acc``: ``(n_frames, 2)``.
    """
    rows = table.select(table.ids == uid)
    order = np.argsort(rows.frame, kind="stable")
    f = rows.frame[order].astype(np.float64)
    c = rows.centers[order]
    new_run = np.r_[True, np.any(np.diff(c, axis=0) != 0, axis=1) | (np.diff(f) > 1)]
    run = np.cumsum(new_run) - 1  # run index of every row
    counts = np.bincount(run)
    key_f = np.bincount(run, weights=f) / counts
    key_c = np.stack([np.bincount(run, weights=c[:, j]) / counts for j in range(2)], axis=1)
    grid = np.arange(1, n_frames + 1, dtype=np.float64)
    xy = np.stack([np.interp(grid, key_f, key_c[:, j]) for j in range(2)], axis=1)
    xy = gaussian_filter1d(xy, sigma=max(smooth, 1) / 3.0, axis=0, mode="nearest")
    vel = np.gradient(xy, axis=0) * fps
    acc = np.gradient(vel, axis=0) * fps
    return vel, acc


def _view_axes(elevation: float) -> tuple[np.ndarray, np.ndarray]:
    """Line of sight and image-down direction for a camera looking up at ``elevation`` rad."""
    view = np.array([0.0, np.sin(elevation), np.cos(elevation)])
    return view, -np.array([0.0, np.cos(elevation), -np.sin(elevation)])


def _best_view(model: SpriteModel, aspect: float, elevations: tuple[float, ...]) -> tuple[np.ndarray, np.ndarray]:
    """The view (one of ``elevations``) giving the level model the silhouette aspect closest to ``aspect``."""
    axes = body_axes(model.kind, np.array([0.0, 0.0, 3.0]), np.zeros(3))
    best, err = _view_axes(elevations[0]), np.inf
    for e in elevations:
        view, down = _view_axes(e)
        spr = render_sprite(model, axes, np.array([1.0, 0.0, 0.0]), down, view, 40.0, 0.0)
        ys, xs = np.nonzero(spr.alpha >= ALPHA_VISIBLE)
        if len(xs) == 0:
            continue
        got = (np.ptp(xs) + 1) / (np.ptp(ys) + 1)
        if abs(np.log(got / max(aspect, 1e-3))) < err:
            best, err = (view, down), abs(np.log(got / max(aspect, 1e-3)))
    return best


def fit_sprite(spr: Sprite, box: np.ndarray) -> Sprite:
    """Resample the visible extent of ``spr`` to fill ``box`` (``x, y, w, h``, rounded to pixels) exactly."""
    ys, xs = np.nonzero(spr.alpha >= ALPHA_VISIBLE)
    x, y, w, h = (int(round(v)) for v in box)
    w, h = max(w, 1), max(h, 1)
    if len(xs) == 0:
        return Sprite(np.zeros((h, w, 3), np.float32), np.zeros((h, w), np.float32), x, y)
    sl = (slice(ys.min(), ys.max() + 1), slice(xs.min(), xs.max() + 1))
    colour = cv2.resize(np.ascontiguousarray(spr.colour[sl]), (w, h), interpolation=cv2.INTER_AREA)
    alpha = cv2.resize(np.ascontiguousarray(spr.alpha[sl]), (w, h), interpolation=cv2.INTER_AREA)
    colour = colour.reshape(h, w, 3)
    alpha = alpha.reshape(h, w)
    # keep the box tight: the outermost rows/columns must stay visible after resampling
    for edge in (alpha[0], alpha[-1], alpha[:, 0], alpha[:, -1]):
        if edge.max() < ALPHA_VISIBLE:
            j = int(edge.argmax())
            edge[j] = ALPHA_VISIBLE
    return Sprite(colour, alpha, x, y)


@dataclass
class ReplaySequence:
    """One sequence prepared for replay rendering."""

    info: SeqInfo
    gt: MotTable
    models: dict[int, SpriteModel]
    vel: dict[int, np.ndarray]
    acc: dict[int, np.ndarray]
    view: dict[int, np.ndarray]  # per track: line of sight (world)
    down: dict[int, np.ndarray]  # per track: image +v direction (world)
    background: np.ndarray
    distractors: Distractors
    noise: np.ndarray | None
    jpeg_quality: int


def prepare(seq: Sequence, cfg: ReplayConfig, rng: np.random.Generator) -> ReplaySequence:
    """Draw the models, postures, background and clutter of a replayed sequence."""
    info = seq.info
    gt = seq.load_gt()
    W, H = info.im_width, info.im_height
    models, vel, acc, views, downs = {}, {}, {}, {}, {}
    for uid in np.unique(gt.ids).tolist():
        b = gt.boxes[gt.ids == uid]
        aspect = float(np.median(b[:, 2] / b[:, 3]))
        models[uid] = make_model(str(rng.choice(list(cfg.types))), rng)
        views[uid], downs[uid] = _best_view(models[uid], aspect, cfg.view_elevations)
        v, a = track_motion(gt, uid, info.seq_length, info.frame_rate, cfg.smooth)
        # image px -> metres in a plane facing the camera (y up), at the track's median scale
        m_per_px = models[uid].span_m / max(float(np.median(b[:, 2:].max(1))), 1.0)
        to_world = np.array([1.0, -1.0]) * m_per_px
        vel[uid] = np.concatenate([v * to_world, np.zeros((len(v), 1))], axis=1)
        acc[uid] = np.concatenate([a * to_world, np.zeros((len(a), 1))], axis=1)
    f0 = W / np.deg2rad(50.0)
    horizon = H / 2 + f0 * rng.uniform(-0.05, 0.35)  # camera looks a little up: horizon low or below the frame
    bg = make_background(cfg.background, rng, W, H, cx=W / 2, cy=horizon, f0=f0)

    distractors = make_distractors(rng, W, H, cfg.birds, cfg.specks)
    noise = make_noise_bank(rng, W, H, rng.uniform(*cfg.noise_sigma))
    quality = int(rng.integers(cfg.jpeg_quality[0], cfg.jpeg_quality[1] + 1))
    return ReplaySequence(info, gt, models, vel, acc, views, downs, bg.under, distractors, noise, quality)


def render_replay_frame(rs: ReplaySequence, frame: int) -> np.ndarray:
    """Render frame ``frame`` (1-based, like the gt) of a replayed sequence."""
    img = rs.background.copy()
    rs.distractors.draw(img, frame - 1)
    rows = rs.gt.at_frame(frame)
    right = np.array([1.0, 0.0, 0.0])
    for k in np.argsort(rows.boxes[:, 2] * rows.boxes[:, 3]).tolist():  # small (far) first
        uid = int(rows.ids[k])
        box = rows.boxes[k]
        model = rs.models[uid]
        axes = body_axes(model.kind, rs.vel[uid][frame - 1], rs.acc[uid][frame - 1])
        size = float(max(box[2], box[3], 4.0)) * 1.5
        spr = render_sprite(model, axes, right, rs.down[uid], rs.view[uid], size, 0.0)
        composite_sprite(img, fit_sprite(spr, box))
    if rs.noise is not None:
        img = cv2.addWeighted(img, 1.0, rs.noise[frame % len(rs.noise)], 1.0, -128.0)
    return img


def check_replay_out(seqs: list[Sequence], out: Path) -> None:
    """One error when the replay of a sequence of ``seqs`` under ``out`` would land on (or inside) that sequence:
    written over its own source, a replay replaces the real frames and gt it reads."""
    for seq in seqs:
        dst, src = (out / seq.name).resolve(), seq.path.resolve()
        if dst == src or src in dst.parents:
            raise SctmotError(
                f"--out {out}: the replay of {seq.name} would be written over the replayed sequence {seq.path} "
                "(its frames and gt); choose an --out outside the replayed root"
            )


def replay_dataset(
    gt_root: str | Path,
    out: str | Path,
    seed: int = 0,
    split: str = "all",
    cfg: ReplayConfig | None = None,
    progress: bool = False,
) -> list[Path]:
    """Render every sequence under ``gt_root`` (MOT layout with gt) into ``out/SEQ``.

    Args:
        gt_root: a dataset root (or one sequence folder) with ``gt/gt.txt`` and ``seqinfo.ini``.
        out: output root.
        seed: drawing seed (types, colours, backgrounds).
        split: ``all``, ``uavswarm-train`` or ``uavswarm-val``.
        cfg: drawing parameters.
        progress: show a tqdm progress bar.

    Returns:
        The written sequence folders.
    """
    cfg = cfg or ReplayConfig()
    seqs = select_split(discover_sequences(gt_root), split)
    out = Path(out)
    check_replay_out(seqs, out)
    cv2.setNumThreads(1)
    written = []
    with tqdm(total=sum(s.info.seq_length for s in seqs), unit="frame", desc="replay", disable=not progress) as bar:
        for seq in seqs:
            rs = prepare(seq, cfg, sequence_rng(seed, "replay:" + seq.name, 0))
            dst = out / seq.name
            clear_frames(dst / "img1")
            params = [cv2.IMWRITE_JPEG_QUALITY, rs.jpeg_quality]
            for f in range(1, rs.info.seq_length + 1):
                ok, buf = cv2.imencode(".jpg", render_replay_frame(rs, f), params)
                (dst / "img1" / f"{f:06d}.jpg").write_bytes(buf.tobytes())
                bar.update(1)
            (dst / "gt").mkdir(parents=True, exist_ok=True)
            shutil.copyfile(seq.gt_path, dst / "gt" / "gt.txt")  # the input gt, byte for byte
            write_seqinfo(replace(rs.info, im_dir="img1", im_ext=".jpg"), dst / "seqinfo.ini")
            written.append(dst)
    return written
