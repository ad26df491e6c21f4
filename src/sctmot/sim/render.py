"""Frame rendering of SynthSwarm: background warp, distractors, UAV sprites, occlusion, blur, noise.

Per frame (all OpenCV/numpy, no per-pixel Python): warp the background panorama for the camera
state; draw unannotated distractors (birds, specks); draw the UAVs far to near; lay the foreground
cloud wisps over them; add sensor noise. Visibility of each UAV is the fraction of its visible
sprite pixels (alpha >= :data:`~sctmot.sim.sprites.ALPHA_VISIBLE`) that are inside the image and not
covered by nearer UAVs or foreground clouds. The gt box is the tight box of the sprite's visible
pixels, clipped to the image, in pixel-edge coordinates (``x`` = first covered column, ``w`` =
number of columns); a UAV is annotated when its visibility is at least ``min_visibility``.

Example:
    >>> import numpy as np
    >>> from sctmot.sim.scene import SceneConfig, make_scene
    >>> scene = make_scene(SceneConfig(size=(320, 192), frames=(20, 20)), np.random.default_rng(0))
    >>> img, rows = render_frame(scene, 0)
    >>> img.shape
    (192, 320, 3)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import cv2
import numpy as np

from sctmot.sim.sprites import ALPHA_VISIBLE, Sprite, render_sprite

if TYPE_CHECKING:
    from sctmot.sim.scene import Scene

_Drawn = tuple[int, Sprite, float]  # (uav index, sprite, range in metres)


@dataclass
class Annotation:
    """One visible UAV in one frame.

    Attributes:
        uav: index of the UAV in the scene (its track id is ``uav + 1``).
        box: ``(x, y, w, h)`` pixel-edge box.
        vis: visibility in [0, 1].
        depth: range (m), for ordering.
    """

    uav: int
    box: tuple[int, int, int, int]
    vis: float
    depth: float


def render_frame(scene: Scene, f: int, uavs: bool = True, noise: bool = True) -> tuple[np.ndarray, list[Annotation]]:
    """Render frame ``f`` (0-based) of ``scene``.

    Args:
        scene: a :class:`~sctmot.sim.scene.Scene`.
        f: frame index.
        uavs: draw the UAVs (``False`` gives the background and distractors only; tests compare the two).
        noise: add sensor noise.

    Returns:
        ``(H, W, 3)`` uint8 BGR image and the annotations of the visible UAVs.
    """
    W, H = scene.width, scene.height
    bg = scene.background
    M = scene.camera.background_affine(f, bg.cx, bg.cy)
    warp = dict(flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT_101)
    has_fg = bg.fg_alpha is not None
    frame = cv2.warpAffine(bg.composite, M, (W, H), **warp)
    under = cv2.warpAffine(bg.under, M, (W, H), **warp) if has_fg else frame
    scene.distractors.draw(under, f)
    if has_fg and under is not frame:
        scene.distractors.draw(frame, f)
    annotations: list[Annotation] = []
    if uavs:
        sprites = _draw_uavs(scene, f, under)
        fg = [
            _fg_patch(scene, M, c) if has_fg and c is not None else None
            for c in (_clip(spr, W, H) for _, spr, _ in sprites)
        ]
        if has_fg:
            _overlay_fg(scene, frame, under, sprites, fg)
        annotations = _visibility(scene, sprites, fg)
    if noise and scene.noise is not None:
        frame = cv2.addWeighted(frame, 1.0, scene.noise[f % len(scene.noise)], 1.0, -128.0)
    return frame, annotations


def _draw_uavs(scene: Scene, f: int, under: np.ndarray) -> list[_Drawn]:
    """Composite every UAV onto ``under`` (far to near); returns ``(uav, sprite, range)`` far to near."""
    W, H = scene.width, scene.height
    uv, rng_m = scene.uv[f], scene.range[f]
    order = np.argsort(-rng_m)
    out = []
    for i in order.tolist():
        u, v = uv[i]
        size = scene.px_per_span[f, i]
        if not np.isfinite(u) or scene.traj.pos[f, i, 2] <= 0:
            continue
        reach = size * 0.8 + 8
        if u < -reach or u > W + reach or v < -reach or v > H + reach:
            continue
        spr = render_sprite(
            scene.models[i],
            scene.axes[f, i],
            scene.right[f, i],
            scene.down[f, i],
            scene.view[f, i],
            size,
            float(scene.camera.roll[f]),
            centre=(float(u), float(v)),
            blur=tuple(scene.blur[f, i]),
        )
        composite_sprite(under, spr)
        out.append((i, spr, float(rng_m[i])))
    return out


def _clip(spr: Sprite, W: int, H: int) -> tuple[slice, slice, slice, slice] | None:
    h, w = spr.alpha.shape
    x0, y0 = max(spr.x0, 0), max(spr.y0, 0)
    x1, y1 = min(spr.x0 + w, W), min(spr.y0 + h, H)
    if x1 <= x0 or y1 <= y0:
        return None
    return slice(y0, y1), slice(x0, x1), slice(y0 - spr.y0, y1 - spr.y0), slice(x0 - spr.x0, x1 - spr.x0)


def composite_sprite(img: np.ndarray, spr: Sprite) -> None:
    """Premultiplied "over" of a sprite onto a uint8 image, in place."""
    c = _clip(spr, img.shape[1], img.shape[0])
    if c is None:
        return
    ry, rx, py, px = c
    a = spr.alpha[py, px][..., None]
    region = img[ry, rx].astype(np.float32)
    img[ry, rx] = np.clip(region * (1 - a) + spr.colour[py, px] * 255.0, 0, 255).astype(np.uint8)


def _fg_patch(scene: Scene, M: np.ndarray, clip: tuple[slice, slice, slice, slice]) -> np.ndarray:
    """Foreground cloud alpha (float in [0, 1]) over the image region of a clipped sprite."""
    ry, rx = clip[0], clip[1]
    Mp = M.copy()
    Mp[:, 2] -= (rx.start, ry.start)
    a = cv2.warpAffine(
        scene.background.fg_alpha,
        Mp,
        (rx.stop - rx.start, ry.stop - ry.start),
        flags=cv2.INTER_LINEAR,
        borderMode=cv2.BORDER_REFLECT_101,
    )
    return a.astype(np.float32) / 255.0


def _overlay_fg(scene: Scene, frame: np.ndarray, under: np.ndarray, sprites: list[_Drawn], fg: list) -> None:
    """Redo ``frame`` inside every sprite region as ``under`` (with the UAVs) under the foreground clouds."""
    colour = scene.background.fg_colour
    for (_, spr, _), a in zip(sprites, fg, strict=True):
        c = _clip(spr, scene.width, scene.height)
        if c is None:
            continue
        ry, rx, _, _ = c
        a = a[..., None]
        frame[ry, rx] = np.clip(under[ry, rx] * (1 - a) + colour * a, 0, 255).astype(np.uint8)


def _visibility(scene: Scene, sprites: list[_Drawn], fg: list) -> list[Annotation]:
    """Annotations (tight boxes + visibility) from the sprites, processing near to far."""
    W, H = scene.width, scene.height
    free_map = np.ones((H, W), np.float32)  # transparency left by the nearer UAVs drawn so far
    out = []
    for (i, spr, rng_m), fg_a in zip(reversed(sprites), reversed(fg), strict=True):
        vis_px = spr.alpha >= ALPHA_VISIBLE
        total = int(np.count_nonzero(vis_px))
        c = _clip(spr, W, H)
        if total == 0 or c is None:
            continue
        ry, rx, py, px = c
        inside = vis_px[py, px]
        rows, cols = inside.any(1), inside.any(0)
        if not rows.any():
            continue
        free = free_map[ry, rx]
        if fg_a is not None:
            free = free * (1.0 - fg_a)
        vis = float(free[inside].sum()) / total
        free_map[ry, rx] *= 1.0 - spr.alpha[py, px]
        y1, x1 = ry.start + int(rows.argmax()), rx.start + int(cols.argmax())
        y2, x2 = ry.stop - int(rows[::-1].argmax()), rx.stop - int(cols[::-1].argmax())
        box = (x1, y1, x2 - x1, y2 - y1)
        if vis >= scene.min_visibility:
            out.append(Annotation(i, box, round(vis, 3), rng_m))
    return out
