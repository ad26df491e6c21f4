"""Frame sources (video, image folder, MOT sequence) and letterbox mapping."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from sctmot.errors import SctmotError
from sctmot.io import SeqInfo, write_seqinfo
from sctmot.io.frames import (
    ImageFolderSource,
    MotSequenceSource,
    VideoSource,
    letterbox,
    letterbox_boxes,
    open_frames,
    read_image,
    unletterbox_boxes,
)

W, H = 64, 48


def _frame(k: int) -> np.ndarray:
    """A frame whose mean brightness encodes its index (survives lossy codecs)."""
    img = np.full((H, W, 3), 20 * k, np.uint8)
    img[:, :, 2] = 200  # red channel constant: checks BGR order
    return img


def _write_video(path: Path, n: int) -> None:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (W, H))
    assert writer.isOpened()
    for k in range(1, n + 1):
        writer.write(_frame(k))
    writer.release()


def test_video_source_yields_one_based_bgr_frames(tmp_path: Path) -> None:
    _write_video(tmp_path / "clip.avi", 5)
    src = open_frames(tmp_path / "clip.avi")
    assert isinstance(src, VideoSource) and len(src) == 5
    frames = list(src)
    assert [f for f, _ in frames] == [1, 2, 3, 4, 5]
    for k, img in frames:
        assert img.shape == (H, W, 3) and img.dtype == np.uint8
        assert abs(float(img[:, :, 0].mean()) - 20 * k) < 4
        assert abs(float(img[:, :, 2].mean()) - 200) < 4
    assert len(list(src)) == 5  # iterating again re-opens the file


def test_image_folder_source_in_name_order(tmp_path: Path) -> None:
    folder = tmp_path / "imgs"
    folder.mkdir()
    for k in (3, 1, 2):
        cv2.imwrite(str(folder / f"img_{k:03d}.png"), _frame(k))
    (folder / "notes.txt").write_text("not an image")
    src = open_frames(folder)
    assert isinstance(src, ImageFolderSource) and len(src) == 3
    assert [(f, int(img[0, 0, 0])) for f, img in src] == [(1, 20), (2, 40), (3, 60)]


def test_mot_sequence_source_reads_img1(tmp_path: Path) -> None:
    seq = tmp_path / "SEQ-01"
    write_seqinfo(SeqInfo("SEQ-01", 2, W, H, im_ext=".png"), seq / "seqinfo.ini")
    (seq / "img1").mkdir()
    for k in (1, 2):
        cv2.imwrite(str(seq / "img1" / f"{k:06d}.png"), _frame(k))
    src = open_frames(seq)
    assert isinstance(src, MotSequenceSource) and len(src) == 2
    assert [(f, int(img[0, 0, 0])) for f, img in src] == [(1, 20), (2, 40)]


def test_frame_source_errors_are_clear(tmp_path: Path) -> None:
    with pytest.raises(SctmotError, match="no such video file or image folder"):
        open_frames(tmp_path / "missing.mp4")
    (tmp_path / "broken.mp4").write_bytes(b"definitely not a video")
    with pytest.raises(SctmotError, match=r"broken.mp4: cannot open video"):
        list(open_frames(tmp_path / "broken.mp4"))
    (tmp_path / "empty").mkdir()
    with pytest.raises(SctmotError, match="no image files"):
        open_frames(tmp_path / "empty")
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "000001.jpg").write_bytes(b"garbage")
    import warnings

    from sctmot.errors import CorruptFrameWarning

    with warnings.catch_warnings(record=True) as caught, pytest.raises(SctmotError, match=r"000001.jpg: cannot read"):
        warnings.simplefilter("always")
        list(open_frames(tmp_path / "bad"))  # no frame decodes: one error, without a warning per file
    assert not [w for w in caught if issubclass(w.category, CorruptFrameWarning)]
    with pytest.raises(SctmotError, match="no such image file"):
        read_image(tmp_path / "nope.png")
    seq = tmp_path / "SEQ"
    write_seqinfo(SeqInfo("SEQ", 2, W, H), seq / "seqinfo.ini")
    with pytest.raises(SctmotError, match="sequence has no image folder"):
        open_frames(seq)
    (seq / "img1").mkdir()
    cv2.imwrite(str(seq / "img1" / "000001.jpg"), _frame(1))
    with pytest.raises(SctmotError, match=r"000002.jpg: no such image, though seqLength=2"):
        open_frames(seq)  # when the source opens, not after frame 1 is tracked
    cv2.imwrite(str(seq / "img1" / "000002.jpg"), _frame(2))
    (seq / "img1" / "000001.jpg").unlink()
    with pytest.raises(SctmotError, match=r"000001.jpg: no such image file"):
        list(open_frames(seq))  # a frame missing in the middle: when it is read


@pytest.mark.parametrize(("shape", "size"), [((48, 64), (32, 32)), ((30, 100), (64, 64)), ((50, 20), (40, 120))])
def test_letterbox_shape_padding_and_box_inverse(shape: tuple[int, int], size: tuple[int, int]) -> None:
    h, w = shape
    img = np.full((h, w, 3), 255, np.uint8)
    out, scale, (px, py) = letterbox(img, size)
    assert out.shape == (size[1], size[0], 3)
    assert scale == pytest.approx(min(size[0] / w, size[1] / h))
    content = np.argwhere(out[:, :, 0] == 255)
    (y0, x0), (y1, x1) = content.min(0), content.max(0)
    assert (x0, y0) == (px, py)
    assert x1 - x0 + 1 == round(w * scale) and y1 - y0 + 1 == round(h * scale)
    assert out[0, 0, 0] == 114 or (px == 0 and py == 0)
    boxes = np.array([[0.0, 0.0, w, h], [1.5, 2.0, 7.0, 9.0]])
    mapped = letterbox_boxes(boxes, scale, (px, py))
    assert mapped[0].tolist() == pytest.approx([px, py, px + w * scale, py + h * scale])
    assert unletterbox_boxes(mapped, scale, (px, py)) == pytest.approx(boxes)


def test_letterbox_grayscale_keeps_channels() -> None:
    out, scale, pad = letterbox(np.zeros((10, 20), np.uint8), (40, 40))
    assert out.shape == (40, 40) and scale == 2.0 and pad == (0, 10)


def test_a_corrupt_or_truncated_frame_is_skipped_with_a_warning(tmp_path: Path) -> None:
    from sctmot.errors import CorruptFrameWarning

    for k in (1, 2, 3):
        cv2.imwrite(str(tmp_path / f"{k:06d}.jpg"), _frame(k))
    good = (tmp_path / "000002.jpg").read_bytes()
    (tmp_path / "000002.jpg").write_bytes(good[:-2])  # the end marker lost: OpenCV still decodes it
    (tmp_path / "000003.jpg").write_bytes(good[: len(good) // 2])  # half a file: OpenCV gives up
    src = open_frames(tmp_path)
    with pytest.warns(CorruptFrameWarning) as caught:
        frames = [f for f, _ in src]
    assert frames == [1] and src.skipped == 2
    assert "000002.jpg: truncated JPEG" in str(caught[0].message) and "frame 3 skipped" in str(caught[1].message)


def test_a_broken_link_among_the_frames_is_skipped_in_its_place_with_a_warning(tmp_path: Path) -> None:
    """It used to vanish from the list, and every later frame moved one number down, off its gt."""
    from sctmot.errors import CorruptFrameWarning

    for k in (1, 3):
        cv2.imwrite(str(tmp_path / f"{k:06d}.jpg"), _frame(k))
    (tmp_path / "000002.jpg").symlink_to(tmp_path / "gone.jpg")
    src = open_frames(tmp_path)
    with pytest.warns(CorruptFrameWarning, match="000002.jpg: a broken link"):
        frames = [f for f, _ in src]
    assert frames == [1, 3] and src.skipped == 1


def test_image_folder_frames_in_natural_order_without_hidden_files(tmp_path: Path) -> None:
    folder = tmp_path / "imgs"
    folder.mkdir()
    for k in (1, 2, 10, 11):  # not zero-padded: 10 after 2
        cv2.imwrite(str(folder / f"{k}.png"), _frame(k))
    (folder / "._1.png").write_bytes(b"\x00\x05\x16\x07")  # a macOS resource fork copied beside the image
    assert [int(img[0, 0, 0]) for _, img in open_frames(folder)] == [20, 40, 200, 220]


def test_a_video_that_stops_decoding_before_its_declared_length_warns(tmp_path: Path) -> None:
    from sctmot.errors import CorruptFrameWarning

    path = tmp_path / "clip.avi"
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 10.0, (W, H))
    rng = np.random.default_rng(0)
    for _ in range(12):
        writer.write((rng.random((H, W, 3)) * 255).astype(np.uint8))  # noise: every frame of many bytes
    writer.release()
    data = bytearray(path.read_bytes())
    start = len(data) * 3 // 10
    data[start : start + 2000] = bytes(2000)  # corrupt data a third of the way in; the header declares 12 frames
    path.write_bytes(bytes(data))
    src = open_frames(path)
    if len(src) != 12:
        pytest.skip(f"this OpenCV build reads {len(src)} frames from the cut header")
    with pytest.warns(CorruptFrameWarning, match="decoding stopped after frame [0-9]+ of the 12"):
        frames = list(src)
    assert 0 < len(frames) < 12


def test_many_corrupt_frames_give_ten_warnings_and_one_count(tmp_path: Path) -> None:
    import warnings

    from sctmot.errors import CorruptFrameWarning

    folder = tmp_path / "imgs"
    folder.mkdir()
    cv2.imwrite(str(folder / "000.png"), _frame(1))
    for k in range(1, 16):
        (folder / f"{k:03d}.png").write_bytes(b"garbage")
    src = open_frames(folder)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        assert len(list(src)) == 1
    messages = [str(w.message) for w in caught if issubclass(w.category, CorruptFrameWarning)]
    assert len(messages) == 11 and messages[-1].endswith("5 more corrupt frame(s) skipped") and src.skipped == 15


@pytest.mark.parametrize("index", [-1, -5, 2**31, 2**70])
def test_a_camera_index_outside_a_device_number_is_one_error(index):
    """A negative index crashed OpenCV (a segmentation fault) when no camera was there; 2**31 and up raised
    cv2.error (audit 5, API1 and TB1)."""
    from sctmot.io.frames import open_frames

    with pytest.raises(SctmotError, match=f"camera {index}: a camera index is a device number"):
        open_frames(index)


def test_a_video_stream_without_a_frame_count_is_tracked_and_a_video_of_no_frame_refused_when_opened(tmp_path):
    """OpenCV reports a negative count for a raw MJPEG stream (tqdm then raised ValueError); a video of no
    decodable frame was refused only after the models had loaded (audit 5, TB2 and LE2)."""
    from sctmot.io.frames import VideoSource

    frames = [np.full((32, 48, 3), 40 * k, np.uint8) for k in range(3)]
    stream = tmp_path / "raw.mjpeg"
    stream.write_bytes(b"".join(cv2.imencode(".jpg", f)[1].tobytes() for f in frames))
    src = VideoSource(stream)
    assert len(src) >= 0 and len(list(src)) >= 1
    empty = tmp_path / "empty.avi"
    writer = cv2.VideoWriter(str(empty), cv2.VideoWriter_fourcc(*"MJPG"), 10, (48, 32))
    writer.release()
    if cv2.VideoCapture(str(empty)).isOpened():  # some builds cannot open it at all: another error, also at once
        with pytest.raises(SctmotError, match="no frame could be decoded"):
            VideoSource(empty)


def test_the_folder_size_check_reads_sizes_as_opencv_decodes_them(tmp_path):
    """An EXIF-rotated JPEG is decoded rotated by OpenCV: the header check must not call the folder mixed; a frame
    above PIL's decompression-bomb limit is left to OpenCV (review of audit 5's DL1 fix)."""
    from PIL import Image

    from sctmot.io.frames import ImageFolderSource

    exif = Image.Exif()
    exif[0x0112] = 6  # rotate 90 degrees on display
    Image.new("RGB", (64, 40), (90, 90, 90)).save(tmp_path / "a.jpg", exif=exif)
    Image.new("RGB", (40, 64), (90, 90, 90)).save(tmp_path / "b.jpg")
    shapes = {img.shape for _, img in ImageFolderSource(tmp_path)}
    assert shapes == {(64, 40, 3)}
    big = tmp_path / "big"
    big.mkdir()
    Image.new("1", (20000, 10000)).save(big / "a.png")  # 2e8 px: PIL refuses to open it by default
    assert len(ImageFolderSource(big)) == 1
