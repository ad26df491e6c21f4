"""A SynthSwarm scene: everything drawn for one sequence before rendering its frames.

:func:`make_scene` draws the swarm (types, sizes, dynamics), the camera path, the background and
the distractors from one random generator, and precomputes the per-frame image quantities the
renderer needs (projected centres, ranges, posture axes, sprite scales, blur vectors).

Example:
    >>> import numpy as np
    >>> scene = make_scene(SceneConfig(size=(320, 192), frames=(30, 30)), np.random.default_rng(0))
    >>> scene.n_frames, scene.uv.shape[-1]
    (30, 2)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from sctmot.sim.background import SKY_STYLES, Background, BackgroundConfig, make_background
from sctmot.sim.camera import CAMERA_MODES, CameraConfig, CameraPath, make_camera
from sctmot.sim.dynamics import FORMATIONS, DynamicsConfig, Perturbation, Trajectories, simulate_swarm
from sctmot.sim.sprites import SpriteModel, body_axes, make_model


@dataclass
class SceneConfig:
    """Per-sequence drawing ranges (defaults are the ``synthswarm`` values).

    Attributes:
        size: ``(width, height)`` of the frames.
        frames: inclusive range of sequence lengths.
        fps: frame rate.
        sprite_px: inclusive range of a sequence's mean sprite span (px); log-uniform.
        sprite_clip: sprite spans are kept inside this range (px).
        types: UAV types, cycled by sequence index for the main type and drawn from for mixed swarms
            (repeat a type to weight it; real swarm datasets are mostly quadrotors).
        mixed_types_prob: probability that a swarm mixes types (otherwise one type per sequence).
        identical_look: every UAV of a swarm is the same sprite model (airframe, colours, span; no mixed swarms): a
            swarm whose looks carry no identity, where appearance cannot tell its members apart.
        spacing_spans: inclusive range of formation spacing in spans of the largest UAV (shrinks mildly for
            large swarms).
        fixedwing_speedup: speed factor of all-fixed-wing swarms.
        birds: inclusive range of bird distractors.
        specks: inclusive range of speck distractors.
        exposure: inclusive range of the exposure time as a fraction of the frame interval (motion blur).
        noise_sigma: inclusive range of sensor noise (grey levels).
        jpeg_quality: inclusive range of JPEG quality.
        min_visibility: UAVs less visible than this are not annotated.
        dynamics: swarm dynamics.
        camera: camera ego-motion.
        background: background drawing.
    """

    size: tuple[int, int] = (640, 384)
    frames: tuple[int, int] = (150, 300)
    fps: float = 30.0
    sprite_px: tuple[float, float] = (9.0, 45.0)
    sprite_clip: tuple[float, float] = (4.0, 60.0)
    types: tuple[str, ...] = ("quadrotor", "hexarotor", "quadrotor", "fixedwing")
    mixed_types_prob: float = 0.25
    identical_look: bool = False
    spacing_spans: tuple[float, float] = (4.0, 10.0)
    fixedwing_speedup: float = 2.0
    birds: tuple[int, int] = (0, 4)
    specks: tuple[int, int] = (0, 8)
    exposure: tuple[float, float] = (0.2, 0.8)
    noise_sigma: tuple[float, float] = (1.0, 5.0)
    jpeg_quality: tuple[int, int] = (75, 95)
    min_visibility: float = 0.15
    dynamics: DynamicsConfig = field(default_factory=DynamicsConfig)
    camera: CameraConfig = field(default_factory=CameraConfig)
    background: BackgroundConfig = field(default_factory=BackgroundConfig)


@dataclass
class Distractors:
    """Unannotated clutter: birds (flapping V shapes) and specks (insects, dust), in image coordinates.

    Attributes:
        birds: ``(K, 6)`` rows ``u0, v0, du, dv, size, phase``.
        specks: ``(S, 5)`` rows ``u0, v0, du, dv, grey``.
    """

    birds: np.ndarray
    specks: np.ndarray

    def draw(self, img: np.ndarray, f: int) -> None:
        """Draw the distractors of frame ``f`` into ``img`` (uint8, in place)."""
        for u0, v0, du, dv, size, phase in self.birds.tolist():
            u, v = u0 + du * f, v0 + dv * f + 0.3 * size * np.sin(0.05 * f + phase)
            flap = 0.45 * size * np.sin(0.6 * f + phase)
            pts = np.array(
                [
                    [u - size, v - flap],
                    [u - 0.3 * size, v - 0.1 * size],
                    [u, v + 0.15 * size],
                    [u + 0.3 * size, v - 0.1 * size],
                    [u + size, v - flap],
                ]
            )
            cv2.polylines(
                img, [np.round(pts * 16).astype(np.int32)], False, (35, 35, 40), max(1, int(size / 5)), cv2.LINE_AA, 4
            )
        for u0, v0, du, dv, grey in self.specks.tolist():
            cv2.circle(
                img,
                (int(round((u0 + du * f) * 16)), int(round((v0 + dv * f) * 16))),
                12,
                (grey, grey, grey),
                -1,
                cv2.LINE_AA,
                4,
            )


@dataclass
class Scene:
    """Everything needed to render one sequence (see :func:`~sctmot.sim.render.render_frame`)."""

    width: int
    height: int
    fps: float
    traj: Trajectories
    camera: CameraPath
    background: Background
    models: list[SpriteModel]
    types: list[str]
    uv: np.ndarray  # (F, N, 2) projected body origin (px)
    range: np.ndarray  # (F, N) metres
    px_per_span: np.ndarray  # (F, N) sprite span (px)
    axes: np.ndarray  # (F, N, 3, 3) body axes
    right: np.ndarray  # (F, N, 3) image +u direction at each UAV (world)
    down: np.ndarray  # (F, N, 3) image +v direction at each UAV (world)
    view: np.ndarray  # (F, N, 3) line of sight
    blur: np.ndarray  # (F, N, 2) image displacement during the exposure (px)
    distractors: Distractors
    noise: np.ndarray | None  # (B, H, W, 3) uint8 noise bank centred on 128
    jpeg_quality: int
    min_visibility: float
    exposure: float = 0.0
    noise_sigma: float = 0.0

    @property
    def n_frames(self) -> int:
        return self.traj.n_frames

    @property
    def n_uav(self) -> int:
        return self.traj.n_uav


def _draw(rng: np.random.Generator, lo_hi: tuple[float, float]) -> float:
    return float(rng.uniform(lo_hi[0], lo_hi[1]))


def make_scene(
    cfg: SceneConfig,
    rng: np.random.Generator,
    index: int = 0,
    n_frames: int | None = None,
    perturb: Perturbation | None = None,
) -> Scene:
    """Draw one sequence's scene.

    Camera mode, primary UAV type and sky style cycle with ``index`` so that any few consecutive
    sequences of a split cover every mode, type and style.

    Args:
        cfg: drawing ranges.
        rng: random generator (the scene is a pure function of its state).
        index: sequence index within its split (stratifies modes/types/styles).
        n_frames: override the length (otherwise drawn from ``cfg.frames``).
        perturb: optional push on one UAV (coupling experiments).
    """
    W, H = cfg.size
    frames = int(n_frames if n_frames is not None else rng.integers(cfg.frames[0], cfg.frames[1] + 1))
    modes = [m for m in CAMERA_MODES if m in cfg.camera.modes]
    mode = modes[index % len(modes)]
    styles = [s for s in SKY_STYLES if s in cfg.background.styles]
    # modes cycle fastest; type and style advance with different offsets per cycle so they do not lock together
    cycle = index // len(modes)
    style = styles[(index + 2 * cycle) % len(styles)]
    primary = cfg.types[(index + cycle) % len(cfg.types)]
    ground = bool(rng.random() < cfg.background.ground_prob)
    elevation = _draw(rng, (0.03, 0.11) if ground else (0.22, 0.55))
    lo, hi = cfg.dynamics.n_uav
    n = int(np.clip(np.floor(np.exp(rng.uniform(np.log(lo), np.log(hi + 1)))), lo, hi))  # log-uniform count
    mixed = rng.random() < cfg.mixed_types_prob
    types = [str(rng.choice(list(cfg.types))) if mixed else primary for _ in range(n)]
    models = [make_model(t, rng) for t in types]
    if cfg.identical_look:  # the whole swarm takes its first UAV's model (the random stream is unchanged)
        mixed, types, models = False, [types[0]] * n, [models[0]] * n
    f0 = W / np.deg2rad(cfg.camera.hfov_deg)
    size_mean = float(np.exp(rng.uniform(np.log(cfg.sprite_px[0]), np.log(cfg.sprite_px[1]))))
    span_mean = float(np.mean([m.span_m for m in models]))
    dyn = DynamicsConfig(**{**cfg.dynamics.__dict__, "n_frames": frames, "fps": cfg.fps})
    if not mixed and primary == "fixedwing":  # fixed-wings cannot hover: they cruise faster
        dyn.speed = (dyn.speed[0] * cfg.fixedwing_speedup, dyn.speed[1] * cfg.fixedwing_speedup)
    span_max = max(m.span_m for m in models)
    spacing = span_max * _draw(rng, cfg.spacing_spans) * float(np.clip((6.0 / n) ** 0.25, 0.6, 1.0))
    traj = simulate_swarm(
        dyn, rng, perturb=perturb, n_uav=n, range_m=f0 * span_mean / size_mean, spacing=spacing, elevation=elevation
    )

    main = traj.group == 0  # (F, N)
    centroid = (traj.pos * main[..., None]).sum(1) / np.maximum(main.sum(1, keepdims=True), 1)
    camera = make_camera(cfg.camera, rng, W, H, centroid, cfg.fps, mode=mode)

    # background canvas covering the whole camera path (plus margin for roll and shake)
    half_w, half_h = W / 2 / f0 + 0.08, H / 2 / f0 + 0.08
    az0, az1 = camera.yaw.min() - half_w, camera.yaw.max() + half_w
    el0, el1 = camera.pitch.min() - half_h, camera.pitch.max() + half_h
    cw, ch = int(np.ceil((az1 - az0) * f0)), int(np.ceil((el1 - el0) * f0))
    background = make_background(
        cfg.background, rng, cw, ch, cx=-az0 * f0, cy=el1 * f0, f0=f0, style=style, ground=ground
    )

    uv, rng_m = camera.project(traj.pos)
    right, down = camera.view_axes(traj.pos)
    view = traj.pos / np.maximum(rng_m[..., None], 1e-9)
    axes = np.zeros(traj.pos.shape + (3,))
    for t in set(types):
        cols = np.array([k for k, ty in enumerate(types) if ty == t])
        axes[:, cols] = body_axes(t, traj.vel[:, cols], traj.acc[:, cols])
    spans = np.array([m.span_m for m in models])
    px = np.clip(camera.f0 * camera.zoom[:, None] * spans[None] / np.maximum(rng_m, 1e-6), *cfg.sprite_clip)
    exposure = _draw(rng, cfg.exposure)
    blur = np.zeros_like(uv)
    blur[1:] = (uv[1:] - uv[:-1]) * exposure
    blur[0] = blur[1] if frames > 1 else 0.0
    blur = np.nan_to_num(blur)

    distractors = make_distractors(rng, W, H, cfg.birds, cfg.specks)
    sigma = _draw(rng, cfg.noise_sigma)
    noise = make_noise_bank(rng, W, H, sigma)
    quality = int(rng.integers(cfg.jpeg_quality[0], cfg.jpeg_quality[1] + 1))
    return Scene(
        W,
        H,
        cfg.fps,
        traj,
        camera,
        background,
        models,
        types,
        uv,
        rng_m,
        px,
        axes,
        right,
        down,
        view,
        blur,
        distractors,
        noise,
        quality,
        cfg.min_visibility,
        exposure,
        sigma,
    )


def scene_summary(scene: Scene) -> dict[str, object]:
    """JSON-ready description of a scene's conditions (for slicing results by condition).

    Keys: camera mode, sky style, ground, UAV types (per track id), whether every UAV is one sprite model
    (``identical_look``), sub-swarm count changes
    (``[frame, groups]`` at frame 1 and at each split/merge, 1-based frames), the main sub-swarm's formation
    changes (``[frame, name]``), blur exposure, noise sigma, JPEG quality and distractor counts.
    """
    traj = scene.traj
    groups = [len(np.unique(g)) for g in traj.group]
    main_leader = np.argmax(traj.is_leader & (traj.group == 0), axis=1)  # (F,) the main sub-swarm's leader
    forms = traj.formation[np.arange(traj.n_frames), main_leader]
    return {
        "camera": scene.camera.mode,
        "sky": scene.background.style,
        "ground": bool(scene.background.ground),
        "fg_clouds": scene.background.fg_alpha is not None,
        "n_uav": scene.n_uav,
        "types": {str(i + 1): t for i, t in enumerate(scene.types)},
        "identical_look": len(scene.models) > 1 and all(m is scene.models[0] for m in scene.models),
        "groups": [[f + 1, int(g)] for f, g in enumerate(groups) if f == 0 or g != groups[f - 1]],
        "formations": [[f + 1, FORMATIONS[int(k)]] for f, k in enumerate(forms) if f == 0 or k != forms[f - 1]],
        "exposure": round(float(scene.exposure), 3),
        "noise_sigma": round(float(scene.noise_sigma), 3),
        "jpeg_quality": int(scene.jpeg_quality),
        "birds": int(len(scene.distractors.birds)),
        "specks": int(len(scene.distractors.specks)),
    }


def make_distractors(
    rng: np.random.Generator, width: int, height: int, birds: tuple[int, int], specks: tuple[int, int]
) -> Distractors:
    """Draw bird and speck distractors (counts in the inclusive ranges) moving across a frame."""
    nb = int(rng.integers(birds[0], birds[1] + 1))
    ns = int(rng.integers(specks[0], specks[1] + 1))
    b = np.column_stack(
        [
            rng.uniform(0, width, nb),
            rng.uniform(0, height * 0.8, nb),
            rng.uniform(-2.5, 2.5, nb),
            rng.uniform(-0.6, 0.6, nb),
            rng.uniform(2.0, 7.0, nb),
            rng.uniform(0, 6.3, nb),
        ]
    )
    s = np.column_stack(
        [
            rng.uniform(0, width, ns),
            rng.uniform(0, height, ns),
            rng.uniform(-4, 4, ns),
            rng.uniform(-3, 3, ns),
            rng.uniform(20, 90, ns),
        ]
    )
    return Distractors(b, s)


def make_noise_bank(rng: np.random.Generator, width: int, height: int, sigma: float) -> np.ndarray | None:
    """Four frames of Gaussian sensor noise (uint8 centred on 128) cycled over a sequence; ``None`` when sigma is 0."""
    if sigma <= 0:
        return None
    noise = rng.standard_normal((4, height, width, 3), dtype=np.float32) * np.float32(sigma) + np.float32(128.5)
    return np.clip(noise, 0, 255).astype(np.uint8)
