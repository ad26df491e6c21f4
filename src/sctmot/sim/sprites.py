"""UAV sprites of SynthSwarm: quadrotor, hexarotor and fixed-wing models drawn at their posture.

A model is a list of 3-D parts in the body frame (columns right, up, forward; units of the span):
thick segments (arms, fuselage, legs), planar polygons (wings, tail, top plate), blobs (motors,
body, gimbal) and semi-transparent discs (spinning rotors, propeller). Each frame the body axes
come from the dynamics (:func:`body_axes`): a multirotor tilts its thrust axis toward
``acceleration + drag * velocity`` (it leans into the direction it accelerates and flies), a
fixed-wing points along its velocity and banks with its lateral acceleration. The parts are
projected orthographically along the line of sight, drawn supersampled with OpenCV and reduced
with area averaging, so even a 4 px target keeps a plausible silhouette; motion blur smears the
patch along its image velocity. The gt box is the tight box of pixels with alpha >= :data:`ALPHA_VISIBLE`.

Example:
    >>> import numpy as np
    >>> model = make_model("quadrotor", np.random.default_rng(0))
    >>> axes = np.eye(3)[None]  # level, facing away from the camera
    >>> spr = render_sprite(model, axes[0], right=np.array([1.0, 0, 0]), down=np.array([0, -1.0, 0]),
    ...                     view=np.array([0, 0, 1.0]), px_per_span=30.0, roll=0.0)
    >>> 20 <= spr.alpha.shape[1] <= 40
    True
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

UAV_TYPES: tuple[str, ...] = ("quadrotor", "hexarotor", "fixedwing")
ALPHA_VISIBLE = 0.2
"""Sprite pixels at or above this alpha count as visible (gt boxes and visibility use it)."""

DETAIL_PX = 14.0
"""Sprites smaller than this (span in px) skip their ``detail`` parts (sub-pixel anyway; saves time)."""

G = 9.81
_UP = np.array([0.0, 1.0, 0.0])

# BGR body colours seen on small UAVs, and rotor-disc shades
_BODY_COLOURS = (
    np.array(
        [
            [30, 30, 32],
            [18, 18, 20],
            [60, 60, 66],
            [215, 215, 215],
            [165, 165, 170],
            [40, 60, 200],
            [40, 110, 230],
            [50, 80, 70],
        ],
        np.float32,
    )
    / 255.0
)
_DISC_COLOURS = np.array([[50, 50, 50], [90, 90, 95], [25, 25, 25]], np.float32) / 255.0

# typical tip-to-tip span (metres) per type
SPAN_M: dict[str, tuple[float, float]] = {"quadrotor": (0.35, 0.6), "hexarotor": (0.8, 1.2), "fixedwing": (1.4, 2.4)}


@dataclass
class Part:
    """One drawable part. ``kind`` is ``seg`` (points[0]->points[1], ``width``), ``poly``, ``blob``
    (points[0], radius ``width``) or ``disc`` (centre points[0], radius ``width``, in the plane of
    body axes ``plane``). ``detail`` parts (motors, gear, gimbal) are skipped below :data:`DETAIL_PX`."""

    kind: str
    points: np.ndarray
    colour: np.ndarray
    width: float = 0.0
    alpha: float = 1.0
    plane: tuple[int, int] = (0, 2)
    detail: bool = False


@dataclass
class _Batch:
    """Parts drawn with one OpenCV call (see :meth:`SpriteModel.compile`)."""

    kind: str
    parts: np.ndarray  # part indices (for the depth order)
    points: np.ndarray  # point indices: (K, 2) strokes, (k,) polygon, (D, 14) discs
    colour: tuple[float, ...]  # BGRA for OpenCV
    width: float
    detail: bool
    alpha: float
    bgr: np.ndarray


@dataclass
class SpriteModel:
    """A UAV model: its type, span (metres) and parts (discs stored as 14-point rings).

    ``points``, ``slices`` and ``centroids`` are the parts' points stacked for one projection per frame.
    """

    kind: str
    span_m: float
    parts: list[Part] = field(default_factory=list)
    points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    slices: list[slice] = field(default_factory=list)
    centroids: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    batches: list[_Batch] = field(default_factory=list)
    batch_centroids: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    batch_widths: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def __post_init__(self) -> None:
        self.compile()

    def compile(self) -> None:
        """Stack the parts' points (call after editing ``parts``)."""
        pts, self.slices, k = [], [], 0
        for p in self.parts:
            q = _circle(p.points[0], p.width, p.plane) if p.kind == "disc" else p.points
            pts.append(q)
            self.slices.append(slice(k, k + len(q)))
            k += len(q)
        self.points = np.concatenate(pts) if pts else np.zeros((0, 3))
        self.centroids = np.array([self.points[sl].mean(0) for sl in self.slices]).reshape(-1, 3)
        # draw batches: strokes of the same kind/colour/width/detail go in one cv2.polylines call (a blob is a
        # zero-length thick stroke), every polygon on its own, all rotor discs in one fillPoly
        groups: dict[tuple, list[int]] = {}
        for i, p in enumerate(self.parts):
            key = (p.kind, i) if p.kind == "poly" else (p.kind, tuple(p.colour.tolist()), p.width, p.detail)
            groups.setdefault(key, []).append(i)
        self.batches = []
        for idx in groups.values():
            first = self.parts[idx[0]]
            if first.kind == "disc":
                pts = np.stack([np.arange(self.slices[i].start, self.slices[i].stop) for i in idx])
            elif first.kind == "poly":
                pts = np.arange(self.slices[idx[0]].start, self.slices[idx[0]].stop)
            else:
                pts = np.array([[self.slices[i].start, self.slices[i].start + (first.kind == "seg")] for i in idx])
            self.batches.append(
                _Batch(
                    first.kind,
                    np.array(idx),
                    pts,
                    (*first.colour.tolist(), 1.0),
                    first.width,
                    first.detail,
                    first.alpha,
                    first.colour,
                )
            )
        self.batch_centroids = np.array([self.centroids[b.parts].mean(0) for b in self.batches]).reshape(-1, 3)
        self.batch_widths = np.array([b.width for b in self.batches])


def _circle(centre: np.ndarray, radius: float, plane: tuple[int, int], k: int = 14) -> np.ndarray:
    ang = np.linspace(0, 2 * np.pi, k, endpoint=False)
    pts = np.repeat(centre[None], k, axis=0).astype(np.float64)
    pts[:, plane[0]] += radius * np.cos(ang)
    pts[:, plane[1]] += radius * np.sin(ang)
    return pts


def make_model(kind: str, rng: np.random.Generator) -> SpriteModel:
    """Draw a UAV model of type ``kind`` (colours and proportions vary per UAV).

    Example:
        >>> make_model("fixedwing", np.random.default_rng(1)).kind
        'fixedwing'
    """
    if kind not in UAV_TYPES:
        raise ValueError(f"unknown UAV type {kind!r}; known: {UAV_TYPES}")
    body = _BODY_COLOURS[rng.integers(len(_BODY_COLOURS))]
    accent = _BODY_COLOURS[rng.integers(len(_BODY_COLOURS))]
    disc = _DISC_COLOURS[rng.integers(len(_DISC_COLOURS))]
    span = float(rng.uniform(*SPAN_M[kind]))
    parts: list[Part] = []
    if kind in ("quadrotor", "hexarotor"):
        n_rot = 4 if kind == "quadrotor" else 6
        r_rot = rng.uniform(0.13, 0.17) if n_rot == 4 else rng.uniform(0.09, 0.11)
        arm = 0.5 - r_rot
        start = np.pi / 4 if n_rot == 4 else 0.0
        ang = start + 2 * np.pi * np.arange(n_rot) / n_rot
        motors = np.stack([arm * np.cos(ang), np.zeros(n_rot), arm * np.sin(ang)], axis=1)
        centre = np.zeros(3)
        for m in motors:
            parts.append(Part("seg", np.stack([centre, m]), body, width=0.045))
            motor = np.stack([m + [0, -0.03, 0], m + [0, 0.05, 0]])  # motor can: gives the arm tips height
            parts.append(Part("seg", motor, accent if n_rot == 6 else body, width=0.05))
            parts.append(Part("disc", m[None] + np.array([[0, 0.045, 0]]), disc, width=r_rot, alpha=0.45))
        plate = 0.12 if n_rot == 4 else 0.14
        sq = np.array([[-1, 0, -1], [1, 0, -1], [1, 0, 1], [-1, 0, 1]], float) * plate
        parts.append(Part("poly", sq + np.array([0, 0.03, 0]), accent, detail=True))
        parts.append(Part("blob", np.array([[0, 0.0, 0.02]]), body, width=float(rng.uniform(0.1, 0.13))))
        parts.append(Part("seg", np.array([[0, -0.08, 0.0], [0, 0.06, 0.0]]), body, width=0.15))  # body block
        parts.append(Part("blob", np.array([[0, -0.07, 0.06]]), _BODY_COLOURS[1], width=0.035, detail=True))  # gimbal
        if rng.random() < 0.75 or n_rot == 6:  # landing gear
            drop = rng.uniform(0.17, 0.26)
            for sx in (-1, 1):
                foot = np.array([sx * 0.13, -drop, 0.0])
                leg = np.stack([np.array([sx * 0.06, -0.03, 0]), foot])
                parts.append(Part("seg", leg, body, width=0.025))
                parts.append(Part("seg", np.stack([foot + [0, 0, -0.12], foot + [0, 0, 0.12]]), body, width=0.025))
    else:
        chord_root, chord_tip = rng.uniform(0.16, 0.22), rng.uniform(0.09, 0.13)
        sweep = rng.uniform(0.0, 0.08)
        length = rng.uniform(0.6, 0.8)
        x_wing = length * 0.12
        wing = np.array(
            [
                [-0.5, 0, x_wing - sweep],
                [0, 0, x_wing + chord_root / 2],
                [0.5, 0, x_wing - sweep],
                [0.5, 0, x_wing - sweep - chord_tip],
                [0, 0, x_wing - chord_root / 2],
                [-0.5, 0, x_wing - sweep - chord_tip],
            ]
        )
        tail_z = -length * 0.5
        htail = np.array(
            [[-0.17, 0, tail_z + 0.06], [0.17, 0, tail_z + 0.02], [0.17, 0, tail_z - 0.04], [-0.17, 0, tail_z - 0.04]]
        )
        fin = np.array(
            [[0, 0, tail_z + 0.08], [0, 0.14, tail_z - 0.02], [0, 0.14, tail_z - 0.07], [0, 0, tail_z - 0.05]]
        )
        parts.append(Part("seg", np.array([[0, 0, length * 0.5], [0, 0.0, tail_z]]), body, width=0.07))
        parts.append(Part("poly", wing, body if rng.random() < 0.7 else accent, width=0.015))
        parts.append(Part("poly", htail, body, width=0.012))
        parts.append(Part("poly", fin, accent, width=0.012))
        parts.append(Part("disc", np.array([[0, 0, length * 0.5 + 0.02]]), disc, width=0.11, alpha=0.4, plane=(0, 1)))
    return SpriteModel(kind=kind, span_m=span, parts=parts)


# --------------------------------------------------------------------------- posture
def body_axes(kind: str, vel: np.ndarray, acc: np.ndarray, drag: float = 0.4) -> np.ndarray:
    """Body axes from the dynamics (the posture cue the paper relies on).

    A multirotor's up axis is its thrust direction ``acc + g·up + drag·vel`` (it leans toward where it
    accelerates and flies); it yaws to its horizontal velocity. A fixed-wing's forward axis is its
    velocity and its up axis the lift direction ``acc + g·up`` made orthogonal to it (bank in turns,
    pitch in climbs).

    Args:
        kind: UAV type.
        vel: ``(..., 3)`` world velocity (m/s).
        acc: ``(..., 3)`` world acceleration (m/s^2).
        drag: lean per unit speed (1/s) of multirotors.

    Returns:
        ``(..., 3, 3)`` matrices whose columns are the body right, up and forward axes in the world frame.
    """
    hvel = vel * np.array([1.0, 0.0, 1.0])
    hnorm = np.linalg.norm(hvel, axis=-1, keepdims=True)
    hint = np.where(hnorm > 0.3, hvel / np.maximum(hnorm, 1e-9), np.array([0.0, 0.0, 1.0]))
    if kind == "fixedwing":
        vnorm = np.linalg.norm(vel, axis=-1, keepdims=True)
        fwd = np.where(vnorm > 0.3, vel / np.maximum(vnorm, 1e-9), hint)
        lift = acc + G * _UP
        up = lift - (lift * fwd).sum(-1, keepdims=True) * fwd
        up = up / np.maximum(np.linalg.norm(up, axis=-1, keepdims=True), 1e-9)
    else:
        thrust = acc + G * _UP + drag * vel
        up = thrust / np.maximum(np.linalg.norm(thrust, axis=-1, keepdims=True), 1e-9)
        fwd = hint - (hint * up).sum(-1, keepdims=True) * up
        fwd = fwd / np.maximum(np.linalg.norm(fwd, axis=-1, keepdims=True), 1e-9)
    right = np.cross(up, fwd)
    return np.stack([right, up, fwd], axis=-1)


# --------------------------------------------------------------------------- rendering
@dataclass
class Sprite:
    """A rendered sprite patch placed in the image.

    Attributes:
        colour: ``(h, w, 3)`` float32 premultiplied BGR in [0, 1].
        alpha: ``(h, w)`` float32 coverage.
        x0: image column of the patch's left edge.
        y0: image row of the patch's top edge.
    """

    colour: np.ndarray
    alpha: np.ndarray
    x0: int
    y0: int


def render_sprite(
    model: SpriteModel,
    axes: np.ndarray,
    right: np.ndarray,
    down: np.ndarray,
    view: np.ndarray,
    px_per_span: float,
    roll: float,
    centre: tuple[float, float] = (0.0, 0.0),
    blur: tuple[float, float] = (0.0, 0.0),
) -> Sprite:
    """Draw ``model`` at posture ``axes`` seen along ``view``.

    Args:
        model: the UAV model.
        axes: ``(3, 3)`` body axes (columns right, up, forward) in the world frame.
        right: ``(3,)`` world direction of the image's +u at the UAV.
        down: ``(3,)`` world direction of the image's +v at the UAV.
        view: ``(3,)`` line-of-sight direction (camera to UAV).
        px_per_span: pixels per span (``f * span / range``).
        roll: camera roll (rad), rotates the drawing in the image.
        centre: sub-pixel image position of the body origin.
        blur: image displacement (px) during the exposure (motion blur).

    Returns:
        The sprite patch and its placement.
    """
    c, s = np.cos(roll), np.sin(roll)
    rot = np.array([[c, -s], [s, c]])
    proj = px_per_span * rot @ np.stack([right, down]) @ axes  # (2, 3) body (span units) -> pixels
    depth = model.batch_centroids @ (axes.T @ view)  # (B,) batch depth along the line of sight
    ss = min(4, max(2, int(round(48.0 / max(px_per_span, 1.0)))))
    blur_len = float(np.hypot(*blur))
    pad = int(np.ceil(0.5 * blur_len)) + 2
    q_all = model.points @ proj.T + np.asarray(centre)  # (K, 2) image pixels
    reach = 0.1 * px_per_span + 1
    lo = np.floor(q_all.min(0) - reach).astype(int) - pad
    hi = np.ceil(q_all.max(0) + reach).astype(int) + pad
    w, h = int(hi[0] - lo[0]), int(hi[1] - lo[1])
    fixed = np.round((q_all - lo) * (ss * 16)).astype(np.int32)  # supersampled, 4 fractional bits
    canvas = np.zeros((h * ss, w * ss, 4), np.float32)
    disc_mask = np.zeros((h * ss, w * ss), np.float32)
    disc_col, disc_alpha, disc_depth = np.zeros(3, np.float32), 0.0, 0.0
    small_sprite = px_per_span < DETAIL_PX
    batches = model.batches
    widths = np.rint(model.batch_widths * (px_per_span * ss)).astype(np.int64).tolist()  # stroke widths (px)
    half = max(1, ss // 2)
    for k in np.argsort(-depth, kind="stable").tolist():  # far first
        b = batches[k]
        if small_sprite and b.detail:
            continue
        wpx = widths[k] if widths[k] > 1 else 1
        if b.kind == "disc":
            cv2.fillPoly(disc_mask, fixed[b.points], 1.0, cv2.LINE_8, shift=4)
            disc_col, disc_alpha, disc_depth = b.bgr, b.alpha, float(depth[k])
        elif b.kind == "seg":
            cv2.polylines(canvas, fixed[b.points], False, b.colour, max(ss, wpx), cv2.LINE_8, 4)
        elif b.kind == "blob":
            cv2.polylines(canvas, fixed[b.points], False, b.colour, 2 * max(half, wpx), cv2.LINE_8, 4)
        else:  # poly, with an outline so an edge-on wing still shows
            poly = fixed[b.points][None]
            cv2.fillPoly(canvas, poly, b.colour, cv2.LINE_8, shift=4)
            cv2.polylines(canvas, poly, True, b.colour, max(half, wpx), cv2.LINE_8, 4)
    small = cv2.resize(canvas, (w, h), interpolation=cv2.INTER_AREA)
    if disc_alpha > 0:
        # semi-transparent rotor discs: behind the opaque parts when they are farther than the body centre
        da = cv2.resize(disc_mask, (w, h), interpolation=cv2.INTER_AREA)[..., None] * disc_alpha
        disc = np.concatenate([da * disc_col, da], axis=2)
        small = small + (1 - small[..., 3:]) * disc if disc_depth > 0 else disc + (1 - da) * small
    if blur_len >= 1.0:
        k = int(np.ceil(blur_len)) | 1
        kern = np.zeros((k, k), np.float32)
        m = k // 2
        d = np.asarray(blur) / 2
        cv2.line(
            kern,
            (int(round(m - d[0])), int(round(m - d[1]))),
            (int(round(m + d[0])), int(round(m + d[1]))),
            1.0,
            1,
            cv2.LINE_AA,
        )
        small = cv2.filter2D(small, -1, kern / kern.sum(), borderType=cv2.BORDER_CONSTANT)
    return Sprite(colour=small[..., :3], alpha=small[..., 3], x0=int(lo[0]), y0=int(lo[1]))
