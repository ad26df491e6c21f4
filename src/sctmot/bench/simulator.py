"""Speed benchmark of SynthSwarm rendering (``sctmot bench simulator``).

Frames per second per core: the benchmark pins OpenCV to one thread and divides the frames by the
process CPU time (``time.process_time``), so other load on a shared machine does not lower the
figure the way wall-clock time would. Stages are timed separately: scene drawing (dynamics, camera,
background, noise bank: once per sequence), frame rendering, and JPEG encoding.

Example:
    >>> r = bench_simulator(size=(160, 96), frames=3, sequences=1)
    >>> r["frames"], r["fps_per_core"] > 0
    (3, True)
"""

from __future__ import annotations

import os
import platform
import time

import cv2
import numpy as np

from sctmot.bench.timer import Stopwatch
from sctmot.sim.presets import load_preset, sequence_rng
from sctmot.sim.render import render_frame
from sctmot.sim.scene import make_scene


def bench_simulator(
    preset: str = "synthswarm",
    size: tuple[int, int] = (640, 384),
    frames: int = 150,
    sequences: int = 8,
    seed: int = 0,
    n_uav: int | None = None,
) -> dict[str, object]:
    """Render ``sequences`` x ``frames`` frames of ``preset`` at ``size`` in memory and time the stages.

    Args:
        preset: simulator preset.
        size: frame size.
        frames: frames per sequence.
        sequences: sequences drawn.
        seed: benchmark seed.
        n_uav: force this many UAVs per sequence (otherwise the preset's range).

    Returns:
        A JSON-ready dict: ``fps_per_core`` (render + JPEG), ``render_fps_per_core``, per-stage CPU
        milliseconds per frame, the mean number of UAVs, and the machine.
    """
    cfg = load_preset(preset)
    cfg.scene.size = tuple(size)
    if n_uav is not None:
        cfg.scene.dynamics.n_uav = (n_uav, n_uav)
    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    scene_sw, render_sw, jpeg_sw = (Stopwatch(time.process_time) for _ in range(3))
    n_uav, n_frames, wall = [], 0, Stopwatch()
    try:
        with wall:
            for i in range(sequences):
                with scene_sw:
                    scene = make_scene(cfg.scene, sequence_rng(seed, "bench", i), index=i, n_frames=frames)
                params = [cv2.IMWRITE_JPEG_QUALITY, scene.jpeg_quality]
                for f in range(scene.n_frames):
                    with render_sw:
                        img, _ = render_frame(scene, f)
                    with jpeg_sw:
                        cv2.imencode(".jpg", img, params)
                n_uav.append(scene.n_uav)
                n_frames += scene.n_frames
    finally:
        cv2.setNumThreads(threads)
    t_scene, t_render, t_jpeg = scene_sw.seconds, render_sw.seconds, jpeg_sw.seconds
    per = 1000.0 / max(n_frames, 1)
    return {
        "preset": preset,
        "size": f"{size[0]}x{size[1]}",
        "sequences": sequences,
        "frames": n_frames,
        "mean_uavs": float(np.mean(n_uav)),
        "fps_per_core": n_frames / max(t_render + t_jpeg, 1e-9),
        "render_fps_per_core": n_frames / max(t_render, 1e-9),
        "fps_with_scene_setup_per_core": n_frames / max(t_scene + t_render + t_jpeg, 1e-9),
        "ms_per_frame": {"render": t_render * per, "jpeg": t_jpeg * per, "scene_setup": t_scene * per},
        "wall_fps": n_frames / max(wall.seconds, 1e-9),
        "machine": f"{platform.machine()} {os.cpu_count()} logical cores, {platform.python_implementation()} "
        f"{platform.python_version()}, OpenCV {cv2.__version__} (1 thread)",
    }
