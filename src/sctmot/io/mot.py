"""MOTChallenge files: ``gt.txt``, ``det.txt``, tracker results and ``seqinfo.ini``.

Layouts handled unchanged (UAVSwarm, MOT-FLY, AIRMOT, MOT17, SynthSwarm)::

    ROOT/SEQ/seqinfo.ini
    ROOT/SEQ/img1/000001.jpg ...
    ROOT/SEQ/gt/gt.txt        frame,id,x,y,w,h,conf,class,vis   (1-based frames, top-left boxes)
    ROOT/SEQ/det/det.txt      frame,-1,x,y,w,h,score,-1,-1,-1
    RES/SEQ.txt               frame,id,x,y,w,h,score,-1,-1,-1

Every reader validates strictly and raises :class:`~sctmot.errors.InputFileError` naming the file,
the line and the problem. Boxes that leave the image (negative x/y at borders) are valid.

Example:
    >>> import numpy as np, tempfile, os
    >>> t = MotTable.from_arrays(frame=[1, 2], ids=[1, 1], boxes=[[0, 0, 4, 4], [1, 0, 4, 4]])
    >>> p = os.path.join(tempfile.mkdtemp(), "r.txt"); write_results(t, p)
    >>> len(read_results(p)), read_results(p).boxes[1].tolist()
    (2, [1.0, 0.0, 4.0, 4.0])
"""

from __future__ import annotations

import configparser
import io
import math
import warnings
from collections.abc import Iterator
from collections.abc import Sequence as SequenceABC
from dataclasses import dataclass, field
from pathlib import Path
from typing import TextIO

import numpy as np

from sctmot.errors import InputFileError, SctmotError
from sctmot.io.atomic import unlink_link
from sctmot.textfile import read_text_file

__all__ = [
    "SeqInfo",
    "MotTable",
    "Sequence",
    "read_seqinfo",
    "write_seqinfo",
    "read_gt",
    "read_det",
    "read_results",
    "write_gt",
    "write_det",
    "write_results",
    "discover_sequences",
    "iter_frames_with_rows",
    "read_text_file",
]


# --------------------------------------------------------------------------- seqinfo.ini
@dataclass
class SeqInfo:
    """The ``[Sequence]`` block of ``seqinfo.ini``."""

    name: str
    seq_length: int
    im_width: int
    im_height: int
    frame_rate: float = 30.0
    im_dir: str = "img1"
    im_ext: str = ".jpg"

    @property
    def diagonal(self) -> float:
        return math.hypot(self.im_width, self.im_height)


_SEQINFO_KEYS = {
    "name": ("name", str),
    "seqlength": ("seq_length", int),
    "imwidth": ("im_width", int),
    "imheight": ("im_height", int),
    "framerate": ("frame_rate", float),
    "imdir": ("im_dir", str),
    "imext": ("im_ext", str),
}


#: The longest sequence a seqinfo.ini may declare: ten million frames (almost four days at 30 fps). A per-frame
#: table of a typo such as 99999999999999 would not fit in memory.
MAX_SEQ_LENGTH = 10_000_000


def read_seqinfo(path: str | Path) -> SeqInfo:
    """Parse ``seqinfo.ini``; missing or non-numeric required keys are a clear error."""
    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, None, "no such file")
    parser = configparser.ConfigParser(interpolation=None)  # a '%' in a name is text, not a reference
    text = read_text_file(path)
    try:
        parser.read_string(text)
    except configparser.Error as exc:
        first = exc.message.splitlines()[0] if exc.message else type(exc).__name__
        raise InputFileError(path, getattr(exc, "lineno", None), f"not an ini file: {first}") from None
    sections = [s for s in parser.sections() if s.lower() == "sequence"]  # [sequence] too: keys are case-free
    if not sections:
        raise InputFileError(path, None, "missing [Sequence] section")
    if len(sections) > 1:
        raise InputFileError(path, None, f"[Sequence] given {len(sections)} times ({', '.join(sections)})")
    sec = parser[sections[0]]
    values: dict[str, object] = {}
    for key, (attr, conv) in _SEQINFO_KEYS.items():
        if key not in sec:
            continue
        try:
            values[attr] = conv(sec[key].strip())
        except ValueError:
            msg = f"{key}={sec[key]!r} is not a valid {conv.__name__}"
            raise InputFileError(path, _ini_line(text, key), msg) from None
    for attr, key in (("seq_length", "seqLength"), ("im_width", "imWidth"), ("im_height", "imHeight")):
        if attr not in values:
            raise InputFileError(path, None, f"missing required key {key}")
        if int(values[attr]) <= 0:  # type: ignore[call-overload]
            raise InputFileError(path, _ini_line(text, key.lower()), f"{key} must be > 0")
        most = MAX_SEQ_LENGTH if attr == "seq_length" else int(MAX_COORD)
        if int(values[attr]) > most:  # type: ignore[call-overload]
            raise InputFileError(path, _ini_line(text, key.lower()), f"{key}={values[attr]} is above {most:,}")
    rate = values.get("frame_rate", 30.0)
    if not (math.isfinite(rate) and rate > 0):  # type: ignore[arg-type]
        raise InputFileError(path, _ini_line(text, "framerate"), f"frameRate must be a positive number, got {rate}")
    values.setdefault("name", path.parent.name)
    ext = str(values.get("im_ext", ".jpg"))
    if ext and not ext.startswith("."):
        values["im_ext"] = "." + ext  # imExt=jpg, as some tools write it
    return SeqInfo(**values)  # type: ignore[arg-type]


def _ini_line(text: str, key: str) -> int | None:
    for i, line in enumerate(text.splitlines(), 1):
        if line.strip().lower().startswith(key):
            return i
    return None


def write_seqinfo(info: SeqInfo, path: str | Path) -> None:
    """Write ``seqinfo.ini`` in the MOTChallenge key order."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fr = int(info.frame_rate) if float(info.frame_rate).is_integer() else info.frame_rate
    path.write_text(
        "[Sequence]\n"
        f"name={info.name}\nimDir={info.im_dir}\nframeRate={fr}\nseqLength={info.seq_length}\n"
        f"imWidth={info.im_width}\nimHeight={info.im_height}\nimExt={info.im_ext}\n"
    )


# --------------------------------------------------------------------------- tables
@dataclass
class MotTable:
    """Rows of a MOT file as column arrays (one row per box).

    Attributes:
        frame: ``(K,)`` int64, 1-based frame numbers.
        ids: ``(K,)`` int64 track ids (``-1`` in detection files).
        boxes: ``(K, 4)`` float64 ``x, y, w, h`` with ``(x, y)`` the top-left corner, pixels.
        score: ``(K,)`` float64 confidence (gt: the "consider" flag).
        cls: ``(K,)`` int64 class (1 = UAV; ``-1`` when absent).
        vis: ``(K,)`` float64 visibility in [0, 1] (``-1`` when absent).
    """

    frame: np.ndarray
    ids: np.ndarray
    boxes: np.ndarray
    score: np.ndarray
    cls: np.ndarray
    vis: np.ndarray
    _index: dict[int, np.ndarray] | None = field(default=None, repr=False, compare=False)

    @classmethod
    def from_arrays(
        cls,
        frame: SequenceABC | np.ndarray,
        ids: SequenceABC | np.ndarray,
        boxes: SequenceABC | np.ndarray,
        score: SequenceABC | np.ndarray | None = None,
        klass: SequenceABC | np.ndarray | None = None,
        vis: SequenceABC | np.ndarray | None = None,
    ) -> MotTable:
        frame = np.asarray(frame, dtype=np.int64).reshape(-1)
        k = len(frame)
        return cls(
            frame=frame,
            ids=np.asarray(ids, dtype=np.int64).reshape(k),
            boxes=np.asarray(boxes, dtype=np.float64).reshape(k, 4),
            score=np.ones(k) if score is None else np.asarray(score, dtype=np.float64).reshape(k),
            cls=np.ones(k, np.int64) if klass is None else np.asarray(klass, dtype=np.int64).reshape(k),
            vis=np.ones(k) if vis is None else np.asarray(vis, dtype=np.float64).reshape(k),
        )

    @classmethod
    def empty(cls) -> MotTable:
        return cls.from_arrays([], [], np.zeros((0, 4)))

    @classmethod
    def concat(cls, tables: SequenceABC[MotTable]) -> MotTable:
        if not tables:
            return cls.empty()
        return cls(
            frame=np.concatenate([t.frame for t in tables]),
            ids=np.concatenate([t.ids for t in tables]),
            boxes=np.concatenate([t.boxes for t in tables]),
            score=np.concatenate([t.score for t in tables]),
            cls=np.concatenate([t.cls for t in tables]),
            vis=np.concatenate([t.vis for t in tables]),
        )

    def __len__(self) -> int:
        return int(self.frame.shape[0])

    def select(self, mask_or_index: np.ndarray) -> MotTable:
        """Rows picked by a boolean mask or an index array."""
        m = mask_or_index
        return MotTable(self.frame[m], self.ids[m], self.boxes[m], self.score[m], self.cls[m], self.vis[m])

    def sorted(self) -> MotTable:
        """Rows ordered by (frame, id)."""
        return self.select(np.lexsort((self.ids, self.frame)))

    def _frame_index(self) -> dict[int, np.ndarray]:
        if self._index is None:
            order = np.argsort(self.frame, kind="stable")
            uniq, starts = np.unique(self.frame[order], return_index=True)
            ends = np.append(starts[1:], len(order)) if len(order) else starts
            self._index = {int(f): order[s:e] for f, s, e in zip(uniq, starts, ends, strict=True)}
        return self._index

    def at_frame(self, frame: int) -> MotTable:
        """Rows of one frame (an empty table when the frame has none)."""
        idx = self._frame_index().get(int(frame))
        return self.select(idx if idx is not None else np.zeros(0, np.int64))

    def frames(self) -> list[int]:
        """Sorted frame numbers that have at least one row."""
        return sorted(self._frame_index())

    @property
    def xyxy(self) -> np.ndarray:
        """``(K, 4)`` boxes as ``x1, y1, x2, y2``."""
        b = self.boxes
        return np.concatenate([b[:, :2], b[:, :2] + b[:, 2:]], axis=1)

    @property
    def centers(self) -> np.ndarray:
        """``(K, 2)`` box centres."""
        return self.boxes[:, :2] + self.boxes[:, 2:] / 2


# --------------------------------------------------------------------------- reading
_KIND_MIN_FIELDS = {"gt": 6, "det": 7, "results": 6}
#: The largest box coordinate or size (pixels) any reader or the tracker accepts: far beyond every real image, and
#: small enough that corners, centres, areas and squared distances stay finite.
MAX_COORD = 1e9
_MAX_INT = 2**31 - 1  # frames and ids beyond it are no MOT file's (and would not fit the int64 columns exactly)


def _read_table(path: str | Path, kind: str, seqinfo: SeqInfo | None, unit_scores: bool = False) -> MotTable:
    path = Path(path)
    if not path.is_file():
        raise InputFileError(path, None, "no such file")
    text = _without_trailing_commas(read_text_file(path))  # UTF-8, a byte-order mark tolerated
    fast = _parse_valid(text, kind, seqinfo, unit_scores)
    if fast is not None:
        return _table(fast, kind, fast.shape[1])
    return _parse_checked(path, text, kind, seqinfo, unit_scores)


def _parse_valid(text: str, kind: str, seqinfo: SeqInfo | None, unit_scores: bool) -> np.ndarray | None:
    """The ``(rows, fields)`` array of a file that passes every check of :func:`_parse_checked`, parsed and checked
    in bulk (a 1 M-row detection file in a tenth of the time and memory); ``None`` when anything is off, and the
    line-by-line parser then names the first bad line."""
    if not text.strip():
        return None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            a = np.loadtxt(io.StringIO(text), delimiter=",", comments=None, ndmin=2, dtype=np.float64)
    except ValueError:
        return None
    if not _KIND_MIN_FIELDS[kind] <= a.shape[1] <= 10 or not np.isfinite(a).all():
        return None
    f, ids, box = a[:, 0], a[:, 1], a[:, 2:6]
    ok = (f == np.floor(f)) & (f >= 1) & (f <= _MAX_INT) & (np.abs(ids) <= _MAX_INT)
    ok &= (box[:, 2] > 0) & (box[:, 3] > 0) & (np.abs(box).max(1) <= MAX_COORD)
    if seqinfo is not None:
        ok &= f <= seqinfo.seq_length
    if unit_scores:
        ok &= (a[:, 6] >= 0) & (a[:, 6] <= 1)
    if kind != "det":
        ok &= (ids == np.floor(ids)) & (ids >= 0)
        if ok.all() and len(np.unique(a[:, :2], axis=0)) != len(a):  # an id twice in a frame
            return None
    return a if ok.all() else None


def _without_trailing_commas(text: str) -> str:
    """``text`` with one trailing comma taken off every line when every non-blank line ends with one (files that
    some tools write, e.g. VisDrone's); the line numbers stay."""
    if not text.rstrip().endswith(","):  # the common case, at no cost: the last line has none
        return text
    lines = text.splitlines()
    filled = [line.rstrip() for line in lines if line.strip()]
    if not filled or not all(line.endswith(",") for line in filled):
        return text
    return "\n".join(line.rstrip()[:-1] if line.strip() else line for line in lines) + "\n"


def _table(a: np.ndarray, kind: str, n_fields: int) -> MotTable:
    """The :class:`MotTable` of checked rows ``a`` ``(rows, >= n_fields)`` of a file with ``n_fields`` fields."""
    if kind == "gt":
        score = a[:, 6] if n_fields >= 7 else np.ones(len(a))
        klass = a[:, 7] if n_fields >= 8 else np.ones(len(a))
        vis = a[:, 8] if n_fields >= 9 else np.ones(len(a))
    else:
        score = a[:, 6] if n_fields >= 7 else np.ones(len(a))
        klass = np.full(len(a), -1)
        vis = np.full(len(a), -1.0)
    return MotTable.from_arrays(a[:, 0], a[:, 1], a[:, 2:6], score, klass, vis)


def _parse_checked(path: Path, text: str, kind: str, seqinfo: SeqInfo | None, unit_scores: bool) -> MotTable:
    """Parse ``text`` line by line, raising :class:`InputFileError` at the first line that breaks a rule."""
    min_fields = _KIND_MIN_FIELDS[kind]
    rows: list[list[float]] = []
    lines: list[int] = []
    n_fields: int | None = None
    for lineno, raw in enumerate(text.splitlines(), 1):
        line = raw.strip()
        if not line:
            continue
        parts = [p.strip() for p in line.split(",")]
        if len(parts) < min_fields or len(parts) > 10:
            raise InputFileError(
                path, lineno, f"expected {min_fields} to 10 comma-separated fields for a {kind} file, got {len(parts)}"
            )
        if n_fields is not None and len(parts) != n_fields:
            raise InputFileError(path, lineno, f"expected {n_fields} fields like the lines above, got {len(parts)}")
        n_fields = len(parts)
        try:
            vals = [float(p) for p in parts]
        except ValueError:
            bad = next(p for p in parts if not _is_float(p))
            raise InputFileError(path, lineno, f"non-numeric field {bad!r}") from None
        if not all(math.isfinite(v) for v in vals):
            raise InputFileError(path, lineno, "NaN or infinite value")
        f = vals[0]
        if f != int(f):
            raise InputFileError(path, lineno, f"frame must be an integer, got {parts[0]}")
        if f < 1:
            raise InputFileError(path, lineno, f"frame must be >= 1 (MOT frames are 1-based), got {int(f)}")
        if f > _MAX_INT or abs(vals[1]) > _MAX_INT:
            raise InputFileError(path, lineno, f"frame and id must be below 2^31, got {parts[0]}, {parts[1]}")
        if seqinfo is not None and f > seqinfo.seq_length:
            raise InputFileError(path, lineno, f"frame {int(f)} > seqLength {seqinfo.seq_length} of {seqinfo.name}")
        if vals[4] <= 0 or vals[5] <= 0:
            raise InputFileError(path, lineno, f"box width and height must be > 0, got w={parts[4]} h={parts[5]}")
        if max(abs(vals[2]), abs(vals[3]), vals[4], vals[5]) > MAX_COORD:  # x + w, w * h would overflow downstream
            msg = f"box x={parts[2]} y={parts[3]} w={parts[4]} h={parts[5]} is out of range (|x|, |y|, w, h <= 1e9 px)"
            raise InputFileError(path, lineno, msg)
        if unit_scores and not 0 <= vals[6] <= 1:
            raise InputFileError(path, lineno, f"score must be in [0, 1] for the tracker, got {parts[6]}")
        if kind != "det" and vals[1] != int(vals[1]):
            raise InputFileError(path, lineno, f"id must be an integer, got {parts[1]}")
        if kind != "det" and vals[1] < 0:
            raise InputFileError(path, lineno, f"id must be >= 0, got {parts[1]} (is this a detection file?)")
        rows.append(vals + [-1.0] * (10 - len(vals)))
        lines.append(lineno)
    if not rows:
        return MotTable.empty()
    table = _table(np.asarray(rows, dtype=np.float64), kind, n_fields or 0)
    if kind != "det":
        _check_unique_ids(table, np.asarray(lines), path)
    return table


def _is_float(s: str) -> bool:
    try:
        float(s)
    except ValueError:
        return False
    return True


def _check_unique_ids(table: MotTable, lines: np.ndarray, path: Path) -> None:
    order = np.lexsort((lines, table.ids, table.frame))
    f, i = table.frame[order], table.ids[order]
    dup = np.flatnonzero((f[1:] == f[:-1]) & (i[1:] == i[:-1]))
    if len(dup):
        k = dup[0]
        first, second = int(lines[order][k]), int(lines[order][k + 1])
        raise InputFileError(
            path, second, f"duplicate id {int(i[k])} in frame {int(f[k])} (first seen on line {first})"
        )


def read_gt(path: str | Path, seqinfo: SeqInfo | None = None) -> MotTable:
    """Read a ground-truth file ``frame,id,x,y,w,h[,conf,class,vis]``.

    Args:
        path: the ``gt.txt`` file.
        seqinfo: when given, frames beyond ``seqLength`` are an error.

    Raises:
        InputFileError: not UTF-8, wrong field count, non-numeric or non-finite value, frame < 1 or
            > seqLength, w/h <= 0, a coordinate or size beyond :data:`MAX_COORD` (1e9 px: corners and areas
            would overflow), a non-integer or negative id, or a duplicate id within a frame.
    """
    return _read_table(path, "gt", seqinfo)


def read_det(path: str | Path, seqinfo: SeqInfo | None = None, unit_scores: bool = False) -> MotTable:
    """Read a detection file ``frame,-1,x,y,w,h,score[,...]`` (ids are not checked; with ``unit_scores``, a score
    outside [0, 1], which the tracker rejects, is an error naming the line)."""
    return _read_table(path, "det", seqinfo, unit_scores)


def read_results(path: str | Path, seqinfo: SeqInfo | None = None) -> MotTable:
    """Read a tracker result file ``frame,id,x,y,w,h[,score,-1,-1,-1]``."""
    return _read_table(path, "results", seqinfo)


# --------------------------------------------------------------------------- writing
def _fmt(v: float) -> str:
    return str(int(v)) if float(v).is_integer() else f"{v:.2f}"


def _rows_text(cols: list[np.ndarray], fmts: list[str | None]) -> list[str]:
    return [
        ",".join(_fmt(v) if f is None else f % v for v, f in zip(row, fmts, strict=True))
        for row in zip(*cols, strict=True)
    ]


def _write_rows(path: str | Path, cols: list[np.ndarray], fmts: list[str | None]) -> None:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    out = _rows_text(cols, fmts)
    path.write_text("\n".join(out) + ("\n" if out else ""))


def write_gt(table: MotTable, path: str | Path) -> None:
    """Write ``frame,id,x,y,w,h,conf,class,vis`` sorted by (frame, id)."""
    t = table.sorted()
    b = t.boxes
    _write_rows(
        path,
        [t.frame, t.ids, b[:, 0], b[:, 1], b[:, 2], b[:, 3], t.score, t.cls, t.vis],
        ["%d", "%d", None, None, None, None, None, "%d", None],
    )


def write_det(table: MotTable, path: str | Path) -> None:
    """Write MOT detections ``frame,-1,x,y,w,h,score,-1,-1,-1`` sorted by frame."""
    t = table.select(np.argsort(table.frame, kind="stable"))
    b, m1 = t.boxes, np.full(len(t), -1)
    _write_rows(
        path,
        [t.frame, m1, b[:, 0], b[:, 1], b[:, 2], b[:, 3], t.score, m1, m1, m1],
        ["%d", "%d", None, None, None, None, "%.4f", "%d", "%d", "%d"],
    )


_RESULT_FMTS: list[str | None] = ["%d", "%d", None, None, None, None, "%.4f", "%d", "%d", "%d"]


def _result_cols(table: MotTable) -> list[np.ndarray]:
    t = table.sorted()
    b, m1 = t.boxes, np.full(len(t), -1)
    return [t.frame, t.ids, b[:, 0], b[:, 1], b[:, 2], b[:, 3], t.score, m1, m1, m1]


def write_results(table: MotTable, path: str | Path) -> None:
    """Write tracker results ``frame,id,x,y,w,h,score,-1,-1,-1`` sorted by (frame, id)."""
    _write_rows(path, _result_cols(table), _RESULT_FMTS)


class ResultsWriter:
    """Tracker results written as they come (frame by frame), flushed each time: an interrupted run leaves a valid
    file for the frames done. Writing frames in order gives the same text as :func:`write_results`. The file is
    opened (and an older one replaced; a symbolic link is replaced by the file, its target left alone) at the first
    :meth:`write`: a run that fails before its first frame leaves what was there.

    Example:
        >>> import tempfile, pathlib
        >>> p = pathlib.Path(tempfile.mkdtemp()) / "r.txt"
        >>> with ResultsWriter(p) as w:
        ...     w.write(MotTable.from_arrays([1], [1], [[0.5, 1, 10, 10]], score=[0.9]))
        >>> p.read_text()
        '1,1,0.50,1,10,10,0.9000,-1,-1,-1\\n'
    """

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        self._fh: TextIO | None = None

    def write(self, table: MotTable) -> None:
        """Append ``table``'s rows (sorted by frame, id) and flush."""
        if self._fh is None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            unlink_link(self.path)  # the file replaces a link: its target is not written through
            self._fh = self.path.open("w")
        for line in _rows_text(_result_cols(table), _RESULT_FMTS):
            self._fh.write(line + "\n")
        self._fh.flush()

    def close(self) -> None:
        if self._fh is not None:
            self._fh.close()

    def __enter__(self) -> ResultsWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# --------------------------------------------------------------------------- sequences
@dataclass
class Sequence:
    """One MOTChallenge sequence folder."""

    path: Path
    info: SeqInfo

    @property
    def name(self) -> str:
        return self.path.name

    @property
    def gt_path(self) -> Path:
        return self.path / "gt" / "gt.txt"

    @property
    def det_path(self) -> Path:
        return self.path / "det" / "det.txt"

    @property
    def img_dir(self) -> Path:
        return self.path / self.info.im_dir

    @property
    def has_images(self) -> bool:
        return self.img_dir.is_dir() and any(self.img_dir.iterdir())

    def image_path(self, frame: int) -> Path:
        """Path of frame ``frame`` (1-based) in MOTChallenge naming ``000001.jpg``."""
        return self.img_dir / f"{frame:06d}{self.info.im_ext}"

    def load_gt(self) -> MotTable:
        return read_gt(self.gt_path, self.info)

    def load_det(self) -> MotTable:
        return read_det(self.det_path, self.info)


def discover_sequences(root: str | Path, names: SequenceABC[str] | None = None) -> list[Sequence]:
    """Sequences under a dataset root (a folder of sequence folders), sorted by name.

    ``root`` may also be a single sequence folder. A sequence folder has a ``seqinfo.ini``;
    folders without one are skipped.

    Args:
        root: e.g. ``UAVSwarm/train`` or ``data/synthswarm/test``.
        names: keep only these sequence names (an unknown name is an error).

    Raises:
        SctmotError: when ``root`` does not exist, is a file, or holds no sequence.
    """
    root = Path(root)
    if root.exists() and not root.is_dir():  # a video, say (sctmot track takes one)
        raise SctmotError(f"{root}: is a file, not a folder of MOT sequences")
    if not root.is_dir():
        raise SctmotError(f"{root}: no such directory")
    if (root / "seqinfo.ini").is_file():
        seq_dirs = [root]
    else:
        seq_dirs = sorted(p for p in root.iterdir() if p.is_dir() and (p / "seqinfo.ini").is_file())
    if not seq_dirs:
        raise SctmotError(f"{root}: no MOTChallenge sequence (a folder with seqinfo.ini) found")
    seqs = [Sequence(p, read_seqinfo(p / "seqinfo.ini")) for p in seq_dirs]
    if names is not None:
        by_name = {s.name: s for s in seqs}
        missing = [n for n in names if n not in by_name]
        if missing:
            raise SctmotError(f"{root}: unknown sequence(s) {missing}")
        seqs = [by_name[n] for n in names]
    return seqs


def iter_frames_with_rows(table: MotTable, seq_length: int) -> Iterator[tuple[int, MotTable]]:
    """Yield ``(frame, rows)`` for frames 1..seq_length, empty tables for frames without rows."""
    for f in range(1, seq_length + 1):
        yield f, table.at_frame(f)


def read_sequence_detections(seqs: SequenceABC[Sequence], det_dir: str | Path | None = None) -> dict[str, MotTable]:
    """Every sequence's detections, read and validated before any work starts.

    Args:
        seqs: the sequences.
        det_dir: folder of ``<SEQ>.txt`` detection files (e.g. from ``sctmot perturb`` or ``sctmot detect``);
            ``None`` reads each sequence's own ``SEQ/det/det.txt``.

    Raises:
        SctmotError: a missing file (named, with its sequence) or a malformed one (file and line).
    """
    out = {}
    for seq in seqs:
        path = seq.det_path if det_dir is None else Path(det_dir) / f"{seq.name}.txt"
        if not path.is_file():
            frames = "" if seq.has_images else f" (and no frames in {seq.img_dir} for a detector to run on)"
            raise SctmotError(f"{path}: no detection file for sequence {seq.name}{frames}")
        out[seq.name] = read_det(path, seq.info, unit_scores=True)
    return out
