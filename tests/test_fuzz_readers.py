"""Fuzzing the readers of user input (#21): whatever the bytes, the MOT and seqinfo readers, the YAML config loader
and ``SCTTracker.update`` either return a valid result or raise the package's own error (``SctmotError``, which
the CLI prints as one line); never another exception, and never a result that breaks the next step (boxes whose
corners overflow, a non-positive image size).
"""

from __future__ import annotations

import math
import os
import warnings
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import HealthCheck, example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp

from sctmot.config import load_config
from sctmot.errors import SctmotError
from sctmot.io.mot import MAX_COORD, read_det, read_gt, read_results, read_seqinfo
from sctmot.tracking import SCTTracker, TrackerConfig

#: Examples per test; ``SCTMOT_FUZZ_EXAMPLES=5000`` for a long hunt.
EXAMPLES = int(os.environ.get("SCTMOT_FUZZ_EXAMPLES", "150"))
FUZZ = settings(max_examples=EXAMPLES, deadline=None, suppress_health_check=[HealthCheck.too_slow])

#: Text likely to reach deep into a MOT line: numbers at the edges of float64, words, blanks.
NUMBER = st.one_of(
    st.integers(-5, 2000).map(str),
    st.floats(allow_nan=True, allow_infinity=True).map(repr),
    st.sampled_from(["1e308", "-1e308", "1e-400", "nan", "inf", "-0", "", " ", "x", "1_0", "0x10", "9" * 30, "1e19"]),
)
MOT_LINE = st.lists(NUMBER, min_size=0, max_size=11).map(",".join)
MOT_TEXT = st.one_of(st.text(max_size=200), st.lists(MOT_LINE, max_size=8).map("\n".join))
INI_KEYS = ["name", "imDir", "frameRate", "seqLength", "imWidth", "imHeight", "imExt", "other"]
INI_LINE = st.tuples(st.sampled_from(INI_KEYS), st.one_of(NUMBER, st.text(max_size=12))).map("=".join)
INI_TEXT = st.one_of(
    st.text(max_size=200),
    st.lists(
        st.one_of(INI_LINE, st.sampled_from(["[Sequence]", "[Other]", "[", "x", "; c", "  k=v"])), max_size=10
    ).map("\n".join),
    st.lists(INI_LINE, max_size=8).map(lambda lines: "[Sequence]\n" + "\n".join(lines)),
)


@pytest.fixture(scope="module")
def scratch(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("fuzz")


def _write(path: Path, data: str | bytes) -> Path:
    if isinstance(data, str):
        path.write_bytes(data.encode("utf-8", "surrogatepass"))
    else:
        path.write_bytes(data)
    return path


# ------------------------------------------------------------------------------------------------ MOT files
@FUZZ
@given(data=st.one_of(MOT_TEXT, st.binary(max_size=200)), kind=st.sampled_from(["gt", "det", "results"]))
@example(data="1,1,1e308,1,1e308,1,1,1,1", kind="gt")
@example(data="1,-1,1,1,1e200,1e200,0.5", kind="det")
@example(data="1e19,1,1,1,1,1", kind="results")
@example(data="1,1e300,1,1,1,1", kind="gt")
@example(data=b"\xef\xbb\xbf1,1,1,1,1,1\r\n", kind="results")
@example(data=b"1,1,1,1,1,1 \xe9", kind="gt")
def test_mot_reader_returns_a_valid_table_or_its_error(scratch, data, kind):
    path = _write(scratch / "mot.txt", data)
    reader = {"gt": read_gt, "det": read_det, "results": read_results}[kind]
    try:
        table = reader(path)
    except SctmotError as exc:
        assert str(path) in str(exc) and "\n" not in str(exc)
        return
    assert np.isfinite(table.xyxy).all() and np.abs(table.boxes).max(initial=0) <= MAX_COORD
    assert (table.boxes[:, 2:] > 0).all() and np.isfinite(table.boxes[:, 2] * table.boxes[:, 3]).all()
    assert (table.frame >= 1).all()
    if kind != "det":
        assert (table.ids >= 0).all()


# ------------------------------------------------------------------------------------------------ seqinfo.ini
@FUZZ
@given(data=st.one_of(INI_TEXT, st.binary(max_size=200)))
@example(data="[Sequence]\nname=100%\nseqLength=3\nimWidth=4\nimHeight=4\n")
@example(data="[Sequence]\nseqLength=3\nimWidth=4\nimHeight=4\nframeRate=nan\n")
@example(data="[Sequence]\nseqLength=3\nseqLength=4\nimWidth=4\nimHeight=4\n")
@example(data=b"\xef\xbb\xbf[Sequence]\nseqLength=3\nimWidth=4\nimHeight=4\n")
@example(data=b"[Sequence]\nname=\xff\nseqLength=3\nimWidth=4\nimHeight=4\n")
def test_seqinfo_reader_returns_a_valid_info_or_its_error(scratch, data):
    path = _write(scratch / "seqinfo.ini", data)
    try:
        info = read_seqinfo(path)
    except SctmotError as exc:
        assert str(path) in str(exc) and "\n" not in str(exc)
        return
    assert info.seq_length > 0 and info.im_width > 0 and info.im_height > 0
    assert math.isfinite(info.frame_rate) and info.frame_rate > 0
    assert all(isinstance(v, str) for v in (info.name, info.im_dir, info.im_ext))


# ------------------------------------------------------------------------------------------------ YAML configs
_SCALARS = st.one_of(
    st.none(),
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.text(max_size=10),
)
_FIELDS = [*TrackerConfig.__dataclass_fields__, "spatial", "nope"]
CONFIG_DOC = st.dictionaries(
    st.sampled_from(_FIELDS),
    st.one_of(
        _SCALARS,
        st.lists(_SCALARS, max_size=3),
        st.dictionaries(st.sampled_from(["sigma", "gate", "recency", "lost_growth", "min_size", "x"]), _SCALARS),
    ),
    max_size=6,
).map(lambda d: yaml.safe_dump(d, allow_unicode=True))


@FUZZ
@given(data=st.one_of(CONFIG_DOC, st.text(max_size=200), st.binary(max_size=120)))
@example(data="when: 2001-13-45\n")
@example(data="[" * 2000)
@example(data="1: 2\n")
@example(data="spatial: 3\n")
@example(data="weights: 5\n")
@example(data=b"smoothing: 0.2 # \xe9\n")
def test_config_loader_returns_a_checked_config_or_its_error(scratch, data):
    path = _write(scratch / "cfg.yaml", data)
    try:
        cfg = load_config(TrackerConfig, path).check()
    except SctmotError as exc:
        assert "\n" not in str(exc)
        return
    assert isinstance(cfg, TrackerConfig)
    assert cfg.weights is None or isinstance(cfg.weights, str)
    for name, value in vars(cfg).items():  # every field has its default's type (ints promote to floats)
        default = getattr(TrackerConfig(), name)
        if default is not None:
            assert type(value) is type(default), (name, value)


# ------------------------------------------------------------------------------------------------ SCTTracker.update
FLOATS = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.floats(-50, 400),
    st.sampled_from([0.0, 1.0, 0.5, -1.0, 1e308, -1e308, 1e-320]),
)
DETS = st.one_of(
    hnp.arrays(np.float64, st.tuples(st.integers(0, 6), st.integers(0, 7)), elements=FLOATS),
    hnp.arrays(np.float64, hnp.array_shapes(min_dims=0, max_dims=3, max_side=4), elements=FLOATS),
    st.lists(st.lists(st.one_of(FLOATS, st.text(max_size=3)), min_size=5, max_size=5), max_size=3),
    st.none(),
)
SIZES = st.one_of(
    st.tuples(st.integers(-5, 4000), st.integers(-5, 4000)),
    st.tuples(FLOATS, FLOATS),
    st.sampled_from([(0, 0), (640,), (640, 480, 3), "640x480", None]),
)


def _plausible(rng: np.random.Generator, n: int) -> np.ndarray:
    xy = rng.uniform(0, 300, (n, 2))
    return np.concatenate([xy, xy + rng.uniform(2, 30, (n, 2)), rng.uniform(0, 1, (n, 1))], 1)


@settings(max_examples=max(EXAMPLES * 2 // 3, 1), deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(size=SIZES, frames=st.lists(DETS, min_size=1, max_size=4), seed=st.integers(0, 2**16))
@example(size=(0, 0), frames=[None], seed=0)
@example(size=(float("nan"), 5.0), frames=[None], seed=0)
@example(size=(640, 480), frames=[np.array([[1e308, 0, 1e308 + 0, 10, 0.9]])], seed=0)
@example(size=(640, 480), frames=[np.array([[0, 0, 10, 10, 1.5]])], seed=0)
@example(size=(640, 480), frames=[[["a", "b", "c", "d", "e"]]], seed=0)
@example(size=(640, 480), frames=[np.array([[-1e300, -1e300, 1e300, 1e300, 0.9]])], seed=0)
def test_tracker_update_returns_tracks_or_its_error(size, frames, seed):
    """Arbitrary frames between plausible ones: each update gives finite ``(M, 6)`` tracks or a ``SctmotError``, and
    a rejected frame leaves the tracker usable."""
    rng = np.random.default_rng(seed)
    try:
        trk = SCTTracker(TrackerConfig(predictor="cv"), image_size=size)
    except SctmotError:
        return
    for dets in [_plausible(rng, 3), *frames, _plausible(rng, 3)]:
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # an overflow or invalid-value warning is a bug too
            try:
                out = trk.update(dets)
            except SctmotError as exc:
                assert "\n" not in str(exc)
                continue
        assert out.ndim == 2 and out.shape[1] == 6 and np.isfinite(out).all()
        assert (out[:, 2] > out[:, 0]).all() and (out[:, 3] > out[:, 1]).all() and (out[:, 4] >= 1).all()
