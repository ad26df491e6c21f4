"""Observer camera of SynthSwarm: pan, tilt, zoom and shake, and the projection of world points.

The camera sits at the world origin and uses an equidistant ("f-theta") lens: a direction with
azimuth ``az`` and elevation ``el`` lands at ``(u, v) = (cx, cy) + f * Rot(roll) @ (az - yaw, pitch - el)``.
The same mapping warps the background panorama (an azimuth/elevation canvas), so UAVs and clouds
move consistently under ego-motion, and image-plane motion is nonlinear whenever the camera pans,
tilts, zooms or shakes.

Example:
    >>> import numpy as np
    >>> cam = CameraPath.still(640, 384, n_frames=2)
    >>> uv, rng_m = cam.project(np.array([[[0.0, 0.0, 50.0]], [[0.0, 0.0, 50.0]]]))
    >>> uv[0, 0].round(1).tolist(), float(rng_m[0, 0])
    ([320.0, 192.0], 50.0)
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

CAMERA_MODES: tuple[str, ...] = ("static", "track", "pan", "zoom")


@dataclass
class CameraConfig:
    """Camera ego-motion parameters.

    Attributes:
        hfov_deg: horizontal field of view at zoom 1.
        modes: modes to draw from: ``static`` (shake only), ``track`` (follows the main sub-swarm with a
            lag, like an operator), ``pan`` (steady pan/tilt sweep), ``zoom`` (tracking while zooming).
        shake: inclusive range of shake amplitude (rad).
        track_lag: inclusive range of the tracking time constant (s).
        pan_rate: inclusive range of pan speed (rad/s).
        zoom: inclusive range of the zoom factor reached in ``zoom`` mode.
    """

    hfov_deg: float = 50.0
    modes: tuple[str, ...] = CAMERA_MODES
    shake: tuple[float, float] = (0.0, 0.003)
    track_lag: tuple[float, float] = (0.4, 1.5)
    pan_rate: tuple[float, float] = (0.01, 0.04)
    zoom: tuple[float, float] = (1.2, 1.7)


@dataclass
class CameraPath:
    """Per-frame camera state.

    Attributes:
        width: image width (px).
        height: image height (px).
        f0: focal length at zoom 1 (px per radian).
        yaw: ``(F,)`` azimuth of the optical axis (rad, positive right).
        pitch: ``(F,)`` elevation of the optical axis (rad, positive up).
        roll: ``(F,)`` image rotation (rad).
        zoom: ``(F,)`` zoom factor (focal length ``f0 * zoom``).
        mode: the drawn mode.
    """

    width: int
    height: int
    f0: float
    yaw: np.ndarray
    pitch: np.ndarray
    roll: np.ndarray
    zoom: np.ndarray
    mode: str = "static"

    @classmethod
    def still(cls, width: int, height: int, n_frames: int, hfov_deg: float = 50.0) -> CameraPath:
        """A motionless camera looking along +Z."""
        z = np.zeros(n_frames)
        return cls(width, height, focal(width, hfov_deg), z, z.copy(), z.copy(), np.ones(n_frames))

    @property
    def n_frames(self) -> int:
        return int(self.yaw.shape[0])

    def project(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image positions and ranges of world points.

        Args:
            pos: ``(F, N, 3)`` world positions.

        Returns:
            ``uv`` ``(F, N, 2)`` pixels and ``range`` ``(F, N)`` metres (negative ``Z`` gives ``nan`` pixels).
        """
        az = np.arctan2(pos[..., 0], pos[..., 2])
        el = np.arctan2(pos[..., 1], np.hypot(pos[..., 0], pos[..., 2]))
        return self.angles_to_pixels(az, el), np.linalg.norm(pos, axis=-1)

    def angles_to_pixels(self, az: np.ndarray, el: np.ndarray) -> np.ndarray:
        """``(F, N)`` azimuth/elevation -> ``(F, N, 2)`` pixels for the per-frame camera state."""
        f = (self.f0 * self.zoom)[:, None]
        da = az - self.yaw[:, None]
        de = self.pitch[:, None] - el
        c, s = np.cos(self.roll)[:, None], np.sin(self.roll)[:, None]
        u = self.width / 2 + f * (c * da - s * de)
        v = self.height / 2 + f * (s * da + c * de)
        return np.stack([u, v], axis=-1)

    def view_axes(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Image-plane right/down unit vectors (world frame) at each point, before the camera roll.

        Args:
            pos: ``(..., 3)`` world positions.

        Returns:
            ``right``, ``down``: ``(..., 3)``; a small world vector ``w`` at the point appears at pixel offset
            ``Rot(roll) @ (w·right, w·down) * f / range``.
        """
        az = np.arctan2(pos[..., 0], pos[..., 2])
        el = np.arctan2(pos[..., 1], np.hypot(pos[..., 0], pos[..., 2]))
        r0 = np.stack([np.cos(az), np.zeros_like(az), -np.sin(az)], axis=-1)
        up = np.stack([-np.sin(el) * np.sin(az), np.cos(el), -np.sin(el) * np.cos(az)], axis=-1)
        return r0, -up

    def background_affine(self, frame: int, canvas_cx: float, canvas_cy: float) -> np.ndarray:
        """``(2, 3)`` affine from the background canvas (``f0`` px/rad, centre at az = el = 0) to the frame."""
        k = float(self.zoom[frame])
        c, s = np.cos(self.roll[frame]), np.sin(self.roll[frame])
        rot = k * np.array([[c, -s], [s, c]])
        # canvas (x, y) -> angles: da = (x - cx_b)/f0 - yaw, de = pitch - el = pitch + (y - cy_b)/f0
        shift = np.array([canvas_cx + self.f0 * self.yaw[frame], canvas_cy - self.f0 * self.pitch[frame]])
        t = np.array([self.width / 2, self.height / 2]) - rot @ shift
        return np.concatenate([rot, t[:, None]], axis=1)


def focal(width: int, hfov_deg: float) -> float:
    """Focal length (px per radian) of an equidistant lens spanning ``hfov_deg`` over ``width`` pixels."""
    return width / np.deg2rad(hfov_deg)


def make_camera(
    cfg: CameraConfig,
    rng: np.random.Generator,
    width: int,
    height: int,
    target: np.ndarray,
    fps: float,
    mode: str | None = None,
) -> CameraPath:
    """Draw a camera path that looks at ``target`` (the main sub-swarm's centroid) in the chosen mode.

    Args:
        cfg: camera parameters.
        rng: random generator.
        width: image width.
        height: image height.
        target: ``(F, 3)`` world point the camera is about (main sub-swarm centroid).
        fps: frame rate.
        mode: force a mode (otherwise drawn from ``cfg.modes``).
    """
    n = target.shape[0]
    t = np.arange(n) / fps
    mode = str(mode or rng.choice(list(cfg.modes)))
    az = np.arctan2(target[:, 0], target[:, 2])
    el = np.arctan2(target[:, 1], np.hypot(target[:, 0], target[:, 2]))
    lag = rng.uniform(*cfg.track_lag)
    pan = rng.uniform(*cfg.pan_rate) * rng.choice([-1, 1])
    zoom_to = rng.uniform(*cfg.zoom)
    amp = rng.uniform(*cfg.shake)
    freqs = rng.uniform(2.0, 7.0, (3, 3))
    phases = rng.uniform(0, 2 * np.pi, (3, 3))
    shake = amp * (np.sin(2 * np.pi * freqs[:, :, None] * t + phases[:, :, None])).sum(1) / 2  # (3, F)
    zoom = np.ones(n)
    if mode in ("track", "zoom"):
        yaw, pitch = _lowpass(az, lag, fps), _lowpass(el, lag, fps)
        if mode == "zoom":
            u = np.clip((t - t[-1] * 0.2) / max(t[-1] * 0.5, 1e-6), 0, 1)
            zoom = 1 + (zoom_to - 1) * u * u * (3 - 2 * u)
    elif mode == "pan":
        yaw = az[0] + pan * (t - t[-1] / 2)
        pitch = el[0] + 0.3 * pan * np.sin(2 * np.pi * t / max(t[-1], 1e-6))
    else:
        yaw, pitch = np.full(n, az[0]), np.full(n, el[0])
    return CameraPath(
        width, height, focal(width, cfg.hfov_deg), yaw + shake[0], pitch + shake[1], shake[2] * 0.5, zoom, mode
    )


def _lowpass(x: np.ndarray, tau: float, fps: float) -> np.ndarray:
    """First-order lag (time constant ``tau`` seconds) starting at ``x[0]``."""
    a = 1.0 - np.exp(-1.0 / (tau * fps))
    y = np.empty_like(x)
    y[0] = x[0]
    for i in range(1, len(x)):
        y[i] = y[i - 1] + a * (x[i] - y[i - 1])
    return y
