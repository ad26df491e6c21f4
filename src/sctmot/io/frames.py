"""Lazy frame sources (video file, image folder, MOTChallenge sequence) and letterbox resizing.

Every source yields ``(frame, image)`` with ``frame`` the 1-based frame number (MOTChallenge
numbering) and ``image`` a BGR ``uint8`` array ``(H, W, 3)``; images are read one at a time.

Example:
    >>> import numpy as np
    >>> img = np.zeros((50, 100, 3), np.uint8)
    >>> out, scale, pad = letterbox(img, (64, 64))
    >>> out.shape, scale, pad
    ((64, 64, 3), 0.64, (0, 16))
    >>> letterbox_boxes(np.array([[10.0, 5, 30, 25]]), scale, pad).round(2).tolist()
    [[6.4, 19.2, 19.2, 32.0]]
    >>> unletterbox_boxes(np.array([[6.4, 19.2, 19.2, 32.0]]), scale, pad).round(6).tolist()
    [[10.0, 5.0, 30.0, 25.0]]
"""

from __future__ import annotations

import numbers
import os
import re
import warnings
from abc import ABC, abstractmethod
from collections.abc import Iterator
from pathlib import Path

import cv2
import numpy as np

from sctmot.errors import CorruptFrameWarning, CorruptImageError, SctmotError
from sctmot.io.mot import Sequence, read_seqinfo

__all__ = [
    "IMAGE_EXTENSIONS",
    "CameraSource",
    "FrameSource",
    "ImageFolderSource",
    "MotSequenceSource",
    "VideoSource",
    "letterbox",
    "letterbox_boxes",
    "letterbox_params",
    "open_frames",
    "read_image",
    "unletterbox_boxes",
]

IMAGE_EXTENSIONS = (".jpg", ".jpeg", ".png", ".bmp", ".tif", ".tiff", ".webp")


def read_image(path: str | Path) -> np.ndarray:
    """Read one image as BGR ``uint8`` ``(H, W, 3)``.

    Raises:
        SctmotError: the file is missing or not a readable image.
    """
    path = Path(path)
    if path.is_symlink() and not path.exists():  # a frame, but unreadable: skipped like a corrupt one, in place
        raise CorruptImageError(f"{path}: a broken link (to {os.readlink(path)})")
    if not path.is_file():
        raise SctmotError(f"{path}: no such image file")
    if path.suffix.lower() in (".jpg", ".jpeg") and not _jpeg_complete(path):  # checked first: libjpeg stays quiet
        raise CorruptImageError(f"{path}: truncated JPEG (no end-of-image marker; OpenCV would fill the rest grey)")
    img = cv2.imread(str(path), cv2.IMREAD_COLOR)
    if img is None:
        raise CorruptImageError(f"{path}: cannot read image (corrupt or unsupported format)")
    return img


def _jpeg_complete(path: Path) -> bool:
    """Whether a JPEG file ends with its end-of-image marker (a few padding bytes after it are allowed); a file that
    does not start like a JPEG counts as complete (decoding it tells what it is)."""
    with path.open("rb") as fh:
        if fh.read(2) != b"\xff\xd8":
            return True
        fh.seek(max(path.stat().st_size - 32, 0))
        return b"\xff\xd9" in fh.read()


#: Corrupt frames warned about one by one; the rest are counted in one warning at the end.
MAX_FRAME_WARNINGS = 10


def _decoded(paths: Iterator[tuple[int, Path]], source: FrameSource) -> Iterator[tuple[int, np.ndarray]]:
    """``(frame, image)`` for every path that decodes; a corrupt frame is skipped with a
    :class:`~sctmot.errors.CorruptFrameWarning` (the first :data:`MAX_FRAME_WARNINGS` one by one, then one count)
    and counted in ``source.skipped``; none decoding is one error, without the warnings."""
    first: CorruptImageError | None = None
    pending: list[str] = []  # held until a frame decodes: a folder of nothing but corrupt files is one error
    yielded = False
    source.skipped = 0
    for frame, p in paths:
        try:
            img = read_image(p)
        except CorruptImageError as exc:
            first = first or exc
            source.skipped += 1
            if source.skipped <= MAX_FRAME_WARNINGS:
                pending.append(f"{exc}; frame {frame} skipped")
            if yielded:
                _warn_frames(pending)
            continue
        yielded = True
        _warn_frames(pending)
        yield frame, img
    if first is not None and not yielded:
        raise SctmotError(f"{first}; no frame of {source.path} could be decoded")
    if source.skipped > MAX_FRAME_WARNINGS:
        _warn_frames([f"{source.path}: {source.skipped - MAX_FRAME_WARNINGS} more corrupt frame(s) skipped"])


def _warn_frames(messages: list[str]) -> None:
    for message in messages:
        warnings.warn(message, CorruptFrameWarning, stacklevel=3)
    messages.clear()


class FrameSource(ABC):
    """An iterable of ``(1-based frame number, BGR uint8 image)``, read lazily.

    Image sequences skip a frame that cannot be decoded (a corrupt or truncated file) with a
    :class:`~sctmot.errors.CorruptFrameWarning` and count it in :attr:`skipped`; a missing file is an error.
    """

    path: Path
    skipped: int = 0

    @abstractmethod
    def __iter__(self) -> Iterator[tuple[int, np.ndarray]]: ...

    @abstractmethod
    def __len__(self) -> int:
        """Number of frames (for a video: the container's frame count, which may be an estimate)."""


class VideoSource(FrameSource):
    """Frames of a video file decoded with OpenCV.

    Example:
        >>> for frame, img in VideoSource("clip.mp4"):  # doctest: +SKIP
        ...     print(frame, img.shape)
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise SctmotError(f"{self.path}: no such video file")
        cap = self._open()
        count = cap.get(cv2.CAP_PROP_FRAME_COUNT)  # a stream without an index (raw MJPEG) gives a negative count
        self._length = int(count) if 0 < count < 2**63 else 0  # 0: unknown, as a camera's
        self.fps = float(cap.get(cv2.CAP_PROP_FPS)) or 30.0
        decoded = cap.read()[0]  # a video of no decodable frame is refused when opened, before any model loads
        cap.release()
        if not decoded:
            raise SctmotError(f"{self.path}: no frame could be decoded")

    def _open(self) -> cv2.VideoCapture:
        cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            cap.release()
            raise SctmotError(f"{self.path}: cannot open video (corrupt or unsupported format)")
        return cap

    def __len__(self) -> int:
        return self._length

    def __iter__(self) -> Iterator[tuple[int, np.ndarray]]:
        frame = 0
        for frame, img in _read(self._open()):
            yield frame, img
        if frame == 0:
            raise SctmotError(f"{self.path}: no frame could be decoded")
        if frame < self._length:  # OpenCV's decoder stops at the first frame it cannot decode
            warnings.warn(
                f"{self.path}: decoding stopped after frame {frame} of the {self._length} the file declares "
                "(corrupt or truncated data); the frames after it are not read",
                CorruptFrameWarning,
                stacklevel=2,
            )


class CameraSource(FrameSource):
    """Live frames of camera ``index`` (OpenCV's device numbering) until the stream ends or the run is stopped.

    Its length is unknown (0).
    """

    #: OpenCV takes a C int; a negative index is its "any camera", which crashes some builds when none exists.
    MAX_INDEX = 2**31 - 1

    def __init__(self, index: int) -> None:
        if isinstance(index, bool) or not isinstance(index, numbers.Integral):
            raise TypeError(f"camera index must be an integer, got {type(index).__name__}")
        if not 0 <= int(index) <= self.MAX_INDEX:
            raise SctmotError(f"camera {index}: a camera index is a device number in [0, {self.MAX_INDEX}]")
        self.index = int(index)
        self.path = Path(f"camera{self.index}")
        cap = self._open()
        self.fps = float(cap.get(cv2.CAP_PROP_FPS)) or 30.0
        cap.release()

    def _open(self) -> cv2.VideoCapture:
        cap = cv2.VideoCapture(self.index)
        if not cap.isOpened():
            cap.release()
            raise SctmotError(f"camera {self.index}: cannot open (no such device, or it is busy)")
        return cap

    def __len__(self) -> int:
        return 0

    def __iter__(self) -> Iterator[tuple[int, np.ndarray]]:
        yield from _read(self._open())


def _read(cap: cv2.VideoCapture) -> Iterator[tuple[int, np.ndarray]]:
    """``(1-based frame, image)`` of an open capture until it ends; the capture is released after."""
    try:
        frame = 0
        while True:
            ok, img = cap.read()
            if not ok:
                return
            frame += 1
            yield frame, img
    finally:
        cap.release()


def natural_key(name: str) -> tuple[tuple[int, int | str], ...]:
    """Sort key of a file name with its digit runs compared as numbers (``2.jpg`` before ``10.jpg``).

    Example:
        >>> sorted(["10.jpg", "2.jpg", "1.jpg", "frame_b.jpg", "frame_a.jpg"], key=natural_key)
        ['1.jpg', '2.jpg', '10.jpg', 'frame_a.jpg', 'frame_b.jpg']
    """
    return tuple((0, int(part)) if part.isdigit() else (1, part) for part in re.split(r"(\d+)", name) if part)


class ImageFolderSource(FrameSource):
    """Images of a folder in natural file-name order (``2.jpg`` before ``10.jpg``; zero-padded names sort as
    they read); frame ``k`` is the ``k``-th image. Hidden files (``.name``, such as macOS's ``._000001.jpg``
    resource forks) and folders are not frames."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        if not self.path.is_dir():
            raise SctmotError(f"{self.path}: no such image folder")
        files = [p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_EXTENSIONS and not p.name.startswith(".")]
        frames = (p for p in files if p.is_file() or (p.is_symlink() and not p.exists()))  # a broken link: a frame
        self.files = sorted(frames, key=lambda p: (natural_key(p.name), p.name))
        if not self.files:
            raise SctmotError(f"{self.path}: no image files ({', '.join(IMAGE_EXTENSIONS)})")
        self._check_sizes()

    def _check_sizes(self) -> None:
        """Refuse a folder of mixed frame sizes when it is opened, from the files' headers (no decoding; about
        0.1 ms per file), so that the mistake costs no work and no earlier results file is replaced by a partial
        one. A file whose header does not read is left to the decoder (a corrupt frame, skipped in place)."""
        from PIL import Image, UnidentifiedImageError

        first = None
        for p in self.files:
            try:
                with warnings.catch_warnings():  # PIL's "decompression bomb" note: OpenCV reads such frames
                    warnings.simplefilter("ignore", Image.DecompressionBombWarning)
                    with Image.open(p) as im:
                        size = im.size
                        if im.getexif().get(0x0112, 1) in (5, 6, 7, 8):  # OpenCV applies the EXIF rotation
                            size = size[::-1]
            except (OSError, UnidentifiedImageError, ValueError, Image.DecompressionBombError):
                continue
            if first is None:
                first = (p, size)
            elif size != first[1]:
                raise SctmotError(
                    f"{p}: {size[0]}x{size[1]} differs from {first[0].name} ({first[1][0]}x{first[1][1]}); one video "
                    "has one frame size"
                )

    def __len__(self) -> int:
        return len(self.files)

    def __iter__(self) -> Iterator[tuple[int, np.ndarray]]:
        size = None
        for frame, img in _decoded(enumerate(self.files, 1), self):
            p = self.files[frame - 1]
            if size is None:
                size = img.shape[:2]
            elif img.shape[:2] != size:
                raise SctmotError(
                    f"{p}: {img.shape[1]}x{img.shape[0]} differs from the folder's first image "
                    f"({size[1]}x{size[0]}); one video has one frame size"
                )
            yield frame, img


class MotSequenceSource(FrameSource):
    """Frames ``1..seqLength`` of a MOTChallenge sequence folder (``img1/000001.jpg`` ...)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self.sequence = Sequence(self.path, read_seqinfo(self.path / "seqinfo.ini"))
        if not self.sequence.img_dir.is_dir():
            raise SctmotError(f"{self.sequence.img_dir}: sequence has no image folder")
        last = self.sequence.image_path(len(self))
        if not last.is_file() and not last.is_symlink():  # a short folder, found before the first frame is tracked
            raise SctmotError(f"{last}: no such image, though seqLength={len(self)} in {self.path / 'seqinfo.ini'}")
        self._check_declared_size()

    def _check_declared_size(self) -> None:
        """The first image against ``seqinfo.ini``'s size, before any work: decoded at 1/8 scale (JPEG decodes
        that in a fraction of the time), so a size within 8 px of the declared one is left to the frame check."""
        first, info = self.sequence.image_path(1), self.sequence.info
        if not first.is_file() or (first.suffix.lower() in (".jpg", ".jpeg") and not _jpeg_complete(first)):
            return  # a missing or truncated first frame is reported when it is read
        small = cv2.imread(str(first), cv2.IMREAD_REDUCED_GRAYSCALE_8)
        if small is not None and small.shape[:2] != (-(-info.im_height // 8), -(-info.im_width // 8)):
            full = read_image(first)
            self._check_size(full, 1)

    def _check_size(self, img: np.ndarray, frame: int) -> None:
        info = self.sequence.info
        if img.shape[:2] != (info.im_height, info.im_width):  # results and scores use the declared size
            raise SctmotError(
                f"{self.sequence.image_path(frame)}: {img.shape[1]}x{img.shape[0]} differs from the "
                f"{info.im_width}x{info.im_height} of {self.path / 'seqinfo.ini'}"
            )

    def __len__(self) -> int:
        return self.sequence.info.seq_length

    def __iter__(self) -> Iterator[tuple[int, np.ndarray]]:
        paths = ((f, self.sequence.image_path(f)) for f in range(1, len(self) + 1))
        for frame, img in _decoded(paths, self):
            self._check_size(img, frame)
            yield frame, img


def open_frames(path: str | int | Path) -> FrameSource:
    """The frame source for ``path``: a MOT sequence folder (has ``seqinfo.ini``), an image folder, a video, or a
    camera index (a number that names no file, e.g. ``0``).

    Raises:
        SctmotError: missing path, empty folder, an unreadable video or a camera that cannot be opened.
    """
    if isinstance(path, numbers.Integral) and not isinstance(path, bool):
        return CameraSource(path)
    if str(path).isdecimal() and not Path(path).exists():
        return CameraSource(int(str(path)))
    path = Path(path)
    if path.is_dir():
        return MotSequenceSource(path) if (path / "seqinfo.ini").is_file() else ImageFolderSource(path)
    if path.is_file():
        return VideoSource(path)
    raise SctmotError(f"{path}: no such video file or image folder")


def letterbox_params(
    image_size: tuple[int, int], size: tuple[int, int]
) -> tuple[float, tuple[int, int], tuple[int, int]]:
    """``(scale, (pad_x, pad_y), (new_w, new_h))`` that fit a ``(W, H)`` image into ``size``, centred."""
    (w, h), (w_out, h_out) = image_size, size
    scale = min(w_out / w, h_out / h)
    nw, nh = max(1, round(w * scale)), max(1, round(h * scale))
    return scale, ((w_out - nw) // 2, (h_out - nh) // 2), (nw, nh)


def letterbox(
    img: np.ndarray, size: tuple[int, int], pad_value: int = 114
) -> tuple[np.ndarray, float, tuple[int, int]]:
    """Resize keeping the aspect ratio and pad to ``size = (W, H)``, the image centred.

    Returns:
        ``(out, scale, (pad_x, pad_y))`` with ``out`` of shape ``(H, W, C)``; an input pixel
        ``(x, y)`` lands at ``(x·scale + pad_x, y·scale + pad_y)``.
    """
    w_out, h_out = size
    scale, (pad_x, pad_y), (nw, nh) = letterbox_params((img.shape[1], img.shape[0]), size)
    resized = cv2.resize(img, (nw, nh), interpolation=cv2.INTER_AREA if scale < 1 else cv2.INTER_LINEAR)
    out = np.full((h_out, w_out, *img.shape[2:]), pad_value, dtype=img.dtype)
    out[pad_y : pad_y + nh, pad_x : pad_x + nw] = resized.reshape(nh, nw, *img.shape[2:])
    return out, scale, (pad_x, pad_y)


def letterbox_boxes(boxes_xyxy: np.ndarray, scale: float, pad: tuple[int, int]) -> np.ndarray:
    """Map ``(K, 4)`` ``x1, y1, x2, y2`` boxes from the original image into the letterboxed one."""
    offset = np.array([pad[0], pad[1], pad[0], pad[1]], dtype=np.float64)
    return np.asarray(boxes_xyxy, dtype=np.float64) * scale + offset


def unletterbox_boxes(boxes_xyxy: np.ndarray, scale: float, pad: tuple[int, int]) -> np.ndarray:
    """Inverse of :func:`letterbox_boxes`: letterboxed ``(K, 4)`` xyxy boxes back to original pixels."""
    offset = np.array([pad[0], pad[1], pad[0], pad[1]], dtype=np.float64)
    return (np.asarray(boxes_xyxy, dtype=np.float64) - offset) / scale


#: The largest frame or network-input side any size option takes (pixels).
MAX_SIDE = 16384


def parse_size(text: str, flag: str = "--size", multiple: int = 2, minimum: int = 32) -> tuple[int, int]:
    """``"640x384"`` -> ``(640, 384)``; both sides must be multiples of ``multiple``, at least ``minimum`` and at
    most :data:`MAX_SIDE`.

    Example:
        >>> parse_size("704x416", "--input", multiple=32)
        (704, 416)
    """
    try:
        w, h = (int(v) for v in text.lower().split("x"))
    except ValueError:
        raise SctmotError(f"{flag} {text!r}: expected WIDTHxHEIGHT, e.g. 640x384") from None
    if not (minimum <= w <= MAX_SIDE and minimum <= h <= MAX_SIDE) or w % multiple or h % multiple:
        raise SctmotError(
            f"{flag} {text!r}: width and height must be multiples of {multiple} from {minimum} to {MAX_SIDE}"
        )
    return w, h
