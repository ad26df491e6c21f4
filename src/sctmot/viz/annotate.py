"""Annotated tracking video (``sctmot track --save-video``, ``sctmot demo``) drawn with supervision.

Every track gets a box and its id in a colour of its own (stable over the video, chosen by id), a trail of its
centre over the last second, and, while it is missed and reported at its predicted position (coasting), corner
marks instead of a full box. The frame number and the pipeline's frame rate are written in the top-left corner.

Example:
    >>> import tempfile, pathlib, numpy as np
    >>> from sctmot.pipeline import FrameTracks
    >>> path = pathlib.Path(tempfile.mkdtemp()) / "v.mp4"
    >>> with TrackVideoWriter(path, (64, 48), fps=10) as video:
    ...     tracks = np.array([[10.0, 10, 20, 20, 1, 0.9]])
    ...     img = video.write(np.zeros((48, 64, 3), np.uint8), FrameTracks(1, tracks, np.zeros(1, bool), tracks[:, :5]))
    >>> img.shape, video.frames
    ((48, 64, 3), 1)
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import cv2
import numpy as np

from sctmot.errors import SctmotError
from sctmot.io.atomic import unlink_link

if TYPE_CHECKING:
    from sctmot.pipeline import FrameTracks

__all__ = ["TrackVideoWriter", "annotate_frame"]


class _Annotators:
    """supervision's annotators, set up once per video (the trace annotator remembers each id's path)."""

    def __init__(self, fps: float, height: int) -> None:
        import supervision as sv

        self.sv = sv
        track = sv.ColorLookup.TRACK
        thin = max(1, round(height / 540))
        self.box = sv.BoxAnnotator(thickness=thin, color_lookup=track)
        self.corner = sv.BoxCornerAnnotator(thickness=thin, corner_length=4 * thin, color_lookup=track)
        self.label = sv.LabelAnnotator(text_scale=0.3 * thin, text_padding=1, color_lookup=track)
        self.trace = sv.TraceAnnotator(trace_length=max(2, round(fps)), thickness=thin, color_lookup=track)


def annotate_frame(
    image: np.ndarray, out: FrameTracks, annotators: _Annotators, fps: float | None = None
) -> np.ndarray:
    """``image`` (BGR, not modified) with ``out``'s tracks drawn (see the module docstring)."""
    sv = annotators.sv
    t = out.tracks
    dets = sv.Detections(
        xyxy=t[:, :4].astype(np.float32),
        confidence=t[:, 5].astype(np.float32),
        class_id=np.zeros(len(t), int),
        tracker_id=t[:, 4].astype(int),
    )
    scene = annotators.trace.annotate(image.copy(), dets)
    seen = ~np.asarray(out.coasting, bool)
    scene = annotators.box.annotate(scene, dets[seen])
    scene = annotators.corner.annotate(scene, dets[~seen])
    scene = annotators.label.annotate(scene, dets, labels=[str(i) for i in dets.tracker_id])
    text = f"frame {out.frame}" + (f"  {fps:.1f} fps" if fps else "")
    cv2.putText(scene, text, (4, 14), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (255, 255, 255), 1, cv2.LINE_AA)
    return scene


class TrackVideoWriter:
    """Writes annotated frames to an mp4 (supervision's ``VideoSink``, codec ``mp4v``).

    Args:
        path: the output ``.mp4``.
        size: ``(width, height)`` of the frames.
        fps: the source's frame rate (the video plays at it; the trail is one second long).
    """

    def __init__(self, path: str | Path, size: tuple[int, int], fps: float) -> None:
        import supervision as sv

        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        unlink_link(self.path)  # the file replaces a link: its target is not written through
        self.frames = 0
        self._annotators = _Annotators(fps, size[1])
        self._sink = sv.VideoSink(str(self.path), sv.VideoInfo(width=size[0], height=size[1], fps=fps))
        try:  # OpenCV's writer refuses some sizes (1x1) and places: newer supervision raises, older writes nothing
            self._sink.__enter__()
            opened = getattr(self._sink, "writer", None) is None or self._sink.writer.isOpened()
            why = "OpenCV's writer did not open"
        except RuntimeError as exc:
            opened, why = False, str(exc)
        if not opened:
            raise SctmotError(f"annotated video {self.path}: cannot write a {size[0]}x{size[1]} video ({why})")

    def write(self, image: np.ndarray, out: FrameTracks, fps: float | None = None) -> np.ndarray:
        """Annotate ``image`` with ``out`` and append it; returns the annotated frame."""
        scene = annotate_frame(image, out, self._annotators, fps)
        self._sink.write_frame(scene)
        self.frames += 1
        return scene

    def close(self) -> None:
        self._sink.__exit__(None, None, None)

    def __enter__(self) -> TrackVideoWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
