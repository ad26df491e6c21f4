"""Backgrounds of SynthSwarm: sky gradients, procedural clouds, sun glare, ground with buildings and tree lines.

A background is a panorama on an azimuth/elevation canvas (``f0`` pixels per radian, the point
``az = el = 0`` at ``(cx, cy)``) large enough for the whole camera path; each frame is one affine
warp of it (:meth:`~sctmot.sim.camera.CameraPath.background_affine`). Foreground cloud wisps are a
separate alpha layer drawn *over* the UAVs, so they occlude targets (and lower their visibility).

Example:
    >>> import numpy as np
    >>> bg = make_background(BackgroundConfig(), np.random.default_rng(0), 200, 120, cx=100.0, cy=60.0)
    >>> bg.under.shape, bg.under.dtype.name
    ((120, 200, 3), 'uint8')
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

SKY_STYLES: tuple[str, ...] = ("clear", "hazy", "overcast", "dusk")

# (zenith, horizon) BGR colours per sky style
_SKY = {
    "clear": ((175, 115, 55), (235, 210, 180)),
    "hazy": ((205, 180, 150), (228, 224, 220)),
    "overcast": ((178, 174, 170), (208, 206, 204)),
    "dusk": ((125, 85, 70), (120, 175, 240)),
}


@dataclass
class BackgroundConfig:
    """Background parameters.

    Attributes:
        styles: sky styles to draw from.
        ground_prob: probability that the view includes ground (the camera then looks near the horizon).
        cloud_cover: inclusive range of background cloud cover (0 = none, 1 = overcast).
        fg_cloud_prob: probability of foreground cloud wisps that occlude UAVs.
        fg_cloud_cover: inclusive range of foreground cloud cover.
        glare_prob: probability of a sun (glare) in or near the view.
        building_prob: probability (given ground) of buildings on the horizon; otherwise a tree line.
    """

    styles: tuple[str, ...] = SKY_STYLES
    ground_prob: float = 0.4
    cloud_cover: tuple[float, float] = (0.0, 0.65)
    fg_cloud_prob: float = 0.35
    fg_cloud_cover: tuple[float, float] = (0.08, 0.25)
    glare_prob: float = 0.35
    building_prob: float = 0.5


@dataclass
class Background:
    """A rendered background panorama.

    Attributes:
        under: ``(Hb, Wb, 3)`` uint8 sky/ground/clouds behind the UAVs.
        composite: ``(Hb, Wb, 3)`` uint8 ``under`` with the foreground clouds on top (what a frame shows
            where there is no UAV); the same array as ``under`` without foreground clouds.
        fg_alpha: ``(Hb, Wb)`` uint8 foreground cloud opacity (0-255), or ``None``.
        fg_colour: ``(3,)`` BGR of the foreground clouds.
        cx: canvas column of azimuth 0.
        cy: canvas row of elevation 0 (the horizon).
        style: sky style.
        ground: whether the panorama has ground below the horizon.
    """

    under: np.ndarray
    composite: np.ndarray
    fg_alpha: np.ndarray | None
    fg_colour: np.ndarray
    cx: float
    cy: float
    style: str
    ground: bool


def fbm(rng: np.random.Generator, height: int, width: int, base: int = 6, octaves: int = 5) -> np.ndarray:
    """Fractal value noise in [0, 1] (``(height, width)`` float32), from upsampled random grids.

    Example:
        >>> n = fbm(np.random.default_rng(0), 32, 48)
        >>> n.shape, bool(0 <= n.min() and n.max() <= 1)
        ((32, 48), True)
    """
    out = np.zeros((height, width), np.float32)
    amp, total = 1.0, 0.0
    for o in range(octaves):
        cells = base * 2**o
        gh, gw = max(2, cells * height // max(height, width) + 2), max(2, cells * width // max(height, width) + 2)
        grid = rng.random((gh, gw)).astype(np.float32)
        out += amp * cv2.resize(grid, (width, height), interpolation=cv2.INTER_CUBIC)
        total += amp
        amp *= 0.5
    out /= total
    lo, hi = float(out.min()), float(out.max())
    return (out - lo) / max(hi - lo, 1e-6)


def _smoothstep(x: np.ndarray) -> np.ndarray:
    x = np.clip(x, 0.0, 1.0)
    return x * x * (3 - 2 * x)


def make_background(
    cfg: BackgroundConfig,
    rng: np.random.Generator,
    width: int,
    height: int,
    cx: float,
    cy: float,
    f0: float | None = None,
    style: str | None = None,
    ground: bool | None = None,
) -> Background:
    """Render a background canvas of ``width x height`` with the horizon at row ``cy``.

    Args:
        cfg: background parameters.
        rng: random generator.
        width: canvas width (px).
        height: canvas height (px).
        cx: canvas column of azimuth 0.
        cy: canvas row of elevation 0 (may lie outside the canvas for sky-only views).
        f0: canvas pixels per radian (sets the scale of clouds and buildings); ``width`` if omitted.
        style: force a sky style.
        ground: force ground on/off (it is only drawn where ``cy`` falls inside the canvas).
    """
    f0 = float(f0 or width)
    style = str(style or rng.choice(list(cfg.styles)))
    ground = bool(rng.random() < cfg.ground_prob) if ground is None else ground
    rows = np.arange(height, dtype=np.float32)
    el = (cy - rows) / f0  # elevation of each row (rad)
    zen, hor = (np.array(c, np.float32) + rng.uniform(-12, 12, 3).astype(np.float32) for c in _SKY[style])
    t = _smoothstep(np.clip(el / 0.6, 0, 1)) ** 0.8
    sky_col = hor[None] * (1 - t[:, None]) + zen[None] * t[:, None]  # (H, 3)
    img = np.repeat(sky_col[:, None, :], width, axis=1)

    # background clouds: thresholded fBm, brighter on top, fading toward the horizon
    cover = rng.uniform(*cfg.cloud_cover)
    if cover > 0.02:
        n = fbm(rng, height, width, base=max(3, int(width / f0 * 4)), octaves=6)
        dens = _smoothstep((n - (1 - cover)) / 0.25) * np.clip(0.3 + el / 0.1, 0, 1)[:, None]
        shade = 0.82 + 0.18 * _smoothstep((n - 0.3) / 0.7)
        white = np.array([245, 245, 245], np.float32) * (0.9 if style != "dusk" else 0.8)
        cloud = white[None, None] * shade[..., None]
        if style == "dusk":
            cloud = cloud * np.array([0.8, 0.9, 1.1], np.float32)
        img = img * (1 - dens[..., None] * 0.9) + cloud * dens[..., None] * 0.9

    # sun glare: soft core plus a wide halo at a random direction near the view
    if rng.random() < cfg.glare_prob:
        sx, sy = rng.uniform(0.1, 0.9) * width, min(cy - rng.uniform(0.05, 0.5) * f0, rng.uniform(0.1, 0.5) * height)
        yy, xx = np.mgrid[0:height, 0:width].astype(np.float32)
        r2 = ((xx - sx) ** 2 + (yy - sy) ** 2) / (0.04 * f0) ** 2
        glare = 255 * (0.9 * np.exp(-r2) + 0.35 * np.exp(-np.sqrt(r2) / 6))
        img = img + glare[..., None] * np.array([0.9, 0.97, 1.0], np.float32)

    has_ground = ground and 0 <= cy < height - 2
    if has_ground:
        _draw_ground(img, rng, cfg, cy, f0, hor)
    under = np.clip(img, 0, 255).astype(np.uint8)

    fg_alpha = None
    composite = under
    fg_colour = np.array([238, 238, 240], np.float32) if style != "dusk" else np.array([190, 205, 230], np.float32)
    if rng.random() < cfg.fg_cloud_prob:
        fc = rng.uniform(*cfg.fg_cloud_cover)
        n = fbm(rng, height, width, base=max(3, int(width / f0 * 3)), octaves=4)
        a = 0.95 * _smoothstep((n - (1 - fc)) / 0.12)
        fg_alpha = np.round(a * 255).astype(np.uint8)
        composite = np.clip(under * (1 - a[..., None]) + fg_colour * a[..., None], 0, 255).astype(np.uint8)
    return Background(under, composite, fg_alpha, fg_colour, float(cx), float(cy), style, has_ground)


def _draw_ground(
    img: np.ndarray, rng: np.random.Generator, cfg: BackgroundConfig, cy: float, f0: float, horizon: np.ndarray
) -> None:
    """Fill the canvas below row ``cy`` with textured ground and a skyline of buildings or trees (in place)."""
    height, width = img.shape[:2]
    y0 = int(np.ceil(cy))
    rows = np.arange(y0, height, dtype=np.float32)
    depth = np.clip((rows - cy) / (0.25 * f0), 0, 1)[:, None, None]  # 0 at the horizon (hazy) -> 1 near
    palette = np.array([[60, 95, 80], [70, 110, 120], [55, 80, 65], [95, 120, 130], [75, 100, 105]], np.float32)
    col_a, col_b = palette[rng.choice(len(palette), 2, replace=False)]
    gh = height - y0
    # fields: a low-frequency patchwork of two ground colours, with fine texture on top
    fields = _smoothstep((fbm(rng, gh, width, base=int(width / f0 * 6) + 3, octaves=3) - 0.5) / 0.08)[..., None]
    tex = fbm(rng, gh, width, base=int(width / f0 * 30) + 8, octaves=5)[..., None]
    ground = (col_a * (1 - fields) + col_b * fields) * (0.7 + 0.6 * tex)
    haze = horizon * 0.85
    img[y0:] = haze * (1 - depth**0.6) + ground * depth**0.6
    # skyline: buildings (rectangles with window rows) or a tree line (bumpy silhouette) on the horizon
    if rng.random() < cfg.building_prob:
        x = 0
        while x < width:
            bw = int(rng.uniform(0.01, 0.06) * f0)
            bh = int(rng.uniform(0.005, 0.05) * f0)
            grey = rng.uniform(55, 150)
            col = (grey + rng.uniform(-10, 10, 3)).astype(np.float32) * 0.65 + haze * 0.35
            top = max(0, y0 - bh)
            img[top : y0 + 1, x : x + bw] = col
            if bw >= 8 and bh >= 8:  # windows: a strided grid, darker or lit
                shade = 0.7 if rng.random() < 0.7 else 1.25
                img[top + 2 : y0 - 1 : 4, x + 2 : x + bw - 1 : 4] = col * shade
            x += bw + int(rng.uniform(0, 0.03) * f0)
    else:
        prof = fbm(rng, 1, width, base=int(width / f0 * 20) + 4, octaves=4)[0]
        h_px = (0.004 + 0.02 * prof) * f0
        col = np.array(rng.choice([[40, 70, 45], [35, 60, 50], [50, 75, 60]]), np.float32) * 0.7 + haze * 0.3
        top = np.clip(y0 - h_px, 0, height).astype(int)
        mask = np.arange(height)[:, None] >= top[None, :]
        mask[y0 + 2 :] = False
        img[mask] = col
