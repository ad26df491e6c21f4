"""Bad input to ``sctmot track`` / ``demo`` / ``detect``: one ``error:`` line, exit 2, nothing deep."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from sctmot.cli import main


def _run(args: list[str], capsys) -> tuple[int, str]:
    with pytest.raises(SystemExit) as exc:
        main(args)
    err = capsys.readouterr().err.strip()
    return int(exc.value.code), err


@pytest.fixture
def folder(tmp_path: Path) -> Path:
    d = tmp_path / "frames"
    d.mkdir()
    for k in range(3):
        cv2.imwrite(str(d / f"{k:03d}.png"), np.full((48, 64, 3), 40 * k, np.uint8))
    return d


def _cases(tmp: Path, folder: Path) -> dict[str, tuple[list[str], str]]:
    (tmp / "broken.mp4").write_bytes(b"not a video at all")
    (tmp / "empty").mkdir()
    (tmp / "afile").write_text("x")
    empty_video = tmp / "empty.mp4"
    cv2.VideoWriter(str(empty_video), cv2.VideoWriter_fourcc(*"mp4v"), 30, (64, 48)).release()
    out = ["--out", str(tmp / "out"), "--predictor", "cv"]
    return {
        "unreadable video": (["track", str(tmp / "broken.mp4"), *out], "broken.mp4"),
        "zero-frame video": (["track", str(empty_video), *out], "empty.mp4"),
        "missing source": (["track", str(tmp / "nope.mp4"), *out], "no such video file or image folder"),
        "folder without images": (["track", str(tmp / "empty"), *out], "no image files"),
        "missing camera": (["track", "7", *out], "camera 7: cannot open"),
        "output is a file": (["track", str(folder), "--out", str(tmp / "afile")], "exists and is not a folder"),
        "demo output is a file": (["demo", "--out", str(tmp / "afile"), "--frames", "2"], "exists and is not a folder"),
        "unknown cmc": (["track", str(folder), *out, "--cmc", "optical"], "Invalid value for '--cmc'"),
        "typo in --set": (["track", str(folder), *out, "--set", "spatial.sigmaa=1"], "sigmaa"),
        "missing onnx": (["track", str(folder), *out, "--detector", str(tmp / "d.onnx")], "no such ONNX file"),
        "detect output is a file": (["detect", "--seqs", str(folder), "--out", str(tmp / "afile")], ""),
    }


CASES = [
    "unreadable video", "zero-frame video", "missing source", "folder without images", "missing camera",
    "output is a file", "demo output is a file", "unknown cmc", "typo in --set", "missing onnx",
    "detect output is a file",
]  # fmt: skip


@pytest.mark.parametrize("case", CASES)
def test_bad_input_is_one_error_line(case, tmp_path, folder, capsys):
    if case == "missing onnx":
        pytest.importorskip("onnxruntime")
    args, expected = _cases(tmp_path, folder)[case]
    code, err = _run(args, capsys)
    assert code == 2 and len(err.splitlines()) == 1 and expected in err and "Traceback" not in err


@pytest.mark.parametrize(
    ("image", "message"),
    [
        (np.zeros((48, 64, 3), np.float32), "float32 \\(scale it to 0-255"),
        (np.zeros((3, 48, 64), np.uint8), "shape \\(3, 48, 64\\)"),
        (np.zeros((48, 64, 3), np.uint16), "uint16"),
        (np.zeros((0, 64, 3), np.uint8), "empty"),
        (None, "got NoneType"),
        ([[0, 1]], "got list"),
    ],
)
def test_pipeline_step_refuses_an_image_it_cannot_read_in_one_error(image, message):
    from sctmot.errors import SctmotError
    from sctmot.pipeline import Pipeline, PipelineConfig
    from sctmot.tracking import TrackerConfig

    pipe = Pipeline(PipelineConfig(tracker=TrackerConfig(predictor="cv"), appearance=None, backend="torch"))
    with pytest.raises(SctmotError, match=f"frame 1: .*{message}"):
        pipe.step(image)
    with pytest.raises(SctmotError, match="frame number 'a'"):
        pipe.step(np.zeros((48, 64, 3), np.uint8), frame="a")


def test_pipeline_step_converts_grey_and_bgra_frames():
    from sctmot.pipeline import Pipeline, PipelineConfig
    from sctmot.tracking import TrackerConfig

    pipe = Pipeline(PipelineConfig(tracker=TrackerConfig(predictor="cv"), appearance=None, backend="torch"))
    for shape in [(48, 64), (48, 64, 1), (48, 64, 4)]:
        image = np.full(shape, 90, np.uint8)
        pipe.reset()
        assert pipe.step(image).frame == 1


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda s: s.Pipeline("flight.mp4"), "config must be a PipelineConfig.*Pipeline\\(\\).run\\(SOURCE\\)"),
        (lambda s: s.Pipeline(tracker=5), "tracker must be an SCTTracker"),
        (lambda s: s.Pipeline(appearance=5), "appearance must be a branch with embed"),
        (lambda s: s.SCTTracker(5), "config must be a TrackerConfig or None, got int"),
        (lambda s: s.SCTTracker(predictor="smtp"), "predictor must be a MotionPredictor or None, got str"),
    ],
)
def test_constructors_name_an_argument_of_the_wrong_type(build, message):
    """``Pipeline(5)`` used to end in ``AttributeError: 'int' object has no attribute 'check'``."""
    import sctmot

    with pytest.raises(TypeError, match=message):
        build(sctmot)


def test_pipeline_takes_the_appearance_branch_by_name():
    from sctmot import Pipeline, PipelineConfig, TrackerConfig

    cfg = PipelineConfig(tracker=TrackerConfig(predictor="cv"), appearance=None, backend="torch")
    pipe = Pipeline(cfg, appearance="appearance-synthswarm")
    assert pipe.config.appearance == "appearance-synthswarm" and callable(pipe.appearance.embed)
    assert cfg.appearance is None  # the caller's config is not changed


def test_the_package_names_the_public_api_without_importing_torch():
    import subprocess
    import sys

    code = (
        "import sys, sctmot; assert 'torch' not in sys.modules; "
        "from sctmot import Pipeline, SCTTracker, TrackerConfig, load_detector, simulate_dataset; "
        "assert set(sctmot.__all__) <= set(dir(sctmot)); print(Pipeline.__module__, SCTTracker.__module__)"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.split() == ["sctmot.pipeline", "sctmot.tracking.tracker"]


@pytest.fixture(scope="module")
def cv_pipe():
    from sctmot import Pipeline, PipelineConfig, TrackerConfig

    return Pipeline(PipelineConfig(tracker=TrackerConfig(predictor="cv"), appearance=None, backend="torch"))


def test_run_takes_bare_images_or_pairs_and_names_any_other_source(cv_pipe):
    image = np.zeros((48, 64, 3), np.uint8)
    assert [o.frame for o in cv_pipe.run([image.copy(), image.copy()])] == [1, 2]  # numbered from 1
    assert [o.frame for o in cv_pipe.run([(5, image.copy()), (6, image.copy())])] == [5, 6]
    for source in (True, b"/x", 0.5, None, image):
        with pytest.raises(TypeError, match="run\\(source\\)"):
            list(cv_pipe.run(source))
    with pytest.raises(TypeError, match="each item must be an image or a \\(frame, image\\) pair"):
        list(cv_pipe.run([1, 2]))


@pytest.mark.parametrize(
    ("call", "error", "message"),
    [
        (lambda s: s.build_predictor("cv", horizon=0), "SctmotError", "horizon = 0"),
        (lambda s: s.build_predictor("kalman", horizon=float("nan")), "SctmotError", "horizon = nan"),
        (lambda s: s.build_predictor("kalman", config=5), "TypeError", "KalmanConfig"),
        (lambda s: s.load_pipeline_config(None, [("min_score", 0.1)]), "TypeError", "overrides must be a mapping"),
        (lambda s: s.load_pipeline_config(None, {"min_score": float("nan")}), "SctmotError", "min_score"),
        (lambda s: s.load_pipeline_config(None, {"nope": 1}), "SctmotError", "^overrides: tracker: unknown field"),
        (lambda s: s.load_pipeline_config({"min_score": 0.1}), "TypeError", "bundled preset's name or a YAML path"),
        (lambda s: s.evaluate_mot(None, None), "TypeError", "gt_root must be a folder path"),
        (lambda s: s.load_detector(None), "TypeError", "weights must be a file path or a bundled name"),
    ],
)
def test_python_api_mistakes_name_the_argument(call, error, message):
    import sctmot

    with pytest.raises(getattr(sctmot, error, TypeError), match=message):
        call(sctmot)


@pytest.mark.parametrize("name", ["bytetrack", "rf-bytetrack"])
def test_baseline_trackers_check_their_input_as_sctmot_does(name):
    pytest.importorskip("boxmot" if name == "bytetrack" else "trackers")
    from sctmot.errors import SctmotError
    from sctmot.tracking import TRACKERS

    cls = TRACKERS.get(name)
    for size in (None, (-640, 480), "640x480"):
        with pytest.raises(SctmotError, match="image_size"):
            cls.from_params(size, {})
    tracker = cls.from_params((640, 480), {})
    for dets in (np.zeros((2, 4)), np.zeros(5), [[10, 10, 20, 20, float("nan")]]):
        with pytest.raises(SctmotError, match="frame 1: detection"):
            tracker.update(dets)
    assert tracker.update(None).shape == (0, 6)


def test_a_baseline_setting_of_the_wrong_type_is_one_error():
    pytest.importorskip("boxmot")
    from sctmot.errors import SctmotError
    from sctmot.tracking import TRACKERS

    for value, message in (("high", "must be a number"), (float("nan"), "must be finite")):
        with pytest.raises(SctmotError, match=f"track_thresh = .* {message}"):
            TRACKERS.get("bytetrack").from_params((640, 480), {"track_thresh": value})


def test_supervision_helpers_name_what_they_take():
    pytest.importorskip("supervision")
    from sctmot import SCTTracker, TrackerConfig
    from sctmot.errors import SctmotError
    from sctmot.integrations.supervision import to_array, to_detections, update_with_detections

    tracker = SCTTracker(TrackerConfig(predictor="cv"), image_size=(640, 480))
    with pytest.raises(TypeError, match="supervision.Detections"):
        update_with_detections(tracker, np.zeros((2, 5)))
    with pytest.raises(TypeError, match="supervision.Detections"):
        to_array(None)
    with pytest.raises(TypeError, match="tracker must have update"):
        update_with_detections("sctmot", None)
    with pytest.raises(SctmotError, match="\\(M, 6\\)"):
        to_detections(np.zeros((2, 5)))
    assert len(to_detections(np.zeros((0, 6)))) == 0


def test_a_pipeline_detector_of_another_type_or_one_reading_priors_is_a_type_error_naming_detector():
    from sctmot import Pipeline, PipelineConfig, TrackerConfig
    from sctmot.errors import SctmotError

    tracker = TrackerConfig(predictor="cv")
    with pytest.raises(TypeError, match="detector must be a weights path or bundled name, an .onnx/.pt file"):
        Pipeline(PipelineConfig(tracker=tracker, appearance=None), detector=5)
    with pytest.raises(SctmotError, match="pipeline config: detector = None must be a weights file"):  # the config's
        Pipeline(PipelineConfig(tracker=tracker, appearance=None, detector=None))

    class ReadsPriors:
        uses_priors = True

        def detect(self, image, priors=None):
            return np.zeros((0, 5))

    with pytest.raises(TypeError, match="detector ReadsPriors has uses_priors = True"):
        Pipeline(PipelineConfig(tracker=tracker, appearance=None), detector=ReadsPriors())


@pytest.mark.parametrize("overlap", [False, True])
def test_a_pipeline_checks_what_a_detector_object_returns_every_frame(overlap):
    from sctmot import Pipeline, PipelineConfig, TrackerConfig
    from sctmot.errors import SctmotError

    class Flaky:  # no uses_priors: taken as False
        def __init__(self) -> None:
            self.calls = 0

        def detect(self, image, priors=None):
            self.calls += 1
            return [[10.0, 10, 20, 20, 0.9]] if self.calls < 3 else None

    cfg = PipelineConfig(tracker=TrackerConfig(predictor="cv", min_hits=1), appearance=None, overlap=overlap)
    pipe = Pipeline(cfg, detector=Flaky())
    frames = []
    with pytest.raises(SctmotError, match="the detector returned None, expected \\(boxes \\(N, 4\\), scores"):
        for out in pipe.run([np.zeros((48, 64, 3), np.uint8) for _ in range(4)]):
            frames.append(out.tracks[:, 4].tolist())
    assert frames == [[1.0], [1.0]]


def test_supervision_tracks_keep_their_detections_class_id_and_data():
    sv = pytest.importorskip("supervision")
    from sctmot import SCTTracker, TrackerConfig
    from sctmot.errors import SctmotError
    from sctmot.integrations.supervision import to_detections, update_with_detections

    tracker = SCTTracker(TrackerConfig(predictor="cv", min_hits=1, report_lost=2), image_size=(640, 480))
    xyxy = np.array([[10.0, 10, 30, 30], [200, 100, 240, 140]])
    for f in range(3):  # the detections in reverse order: fields follow the boxes, not the rows
        rows = [1, 0] if f % 2 else [0, 1]
        score, cls, name = np.array([0.9, 0.8])[rows], np.array([3, 5])[rows], np.array(["quad", "wing"])[rows]
        dets = sv.Detections(xyxy=xyxy[rows] + f, confidence=score, class_id=cls, data={"class_name": name})
        out = update_with_detections(tracker, dets)
        assert out.tracker_id.tolist() == [1, 2]
        assert out.class_id.tolist() == [3, 5] and out.data["class_name"].tolist() == ["quad", "wing"]
    one = sv.Detections(xyxy=xyxy[1:] + 3, confidence=np.array([0.8]), class_id=np.array([5]),
                        data={"class_name": np.array(["wing"])})  # fmt: skip
    out = update_with_detections(tracker, one)  # track 1 coasts: matched to no detection, keeps its last fields
    assert out.data["coasting"].tolist() == [True, False]
    assert out.class_id.tolist() == [3, 5] and out.data["class_name"].tolist() == ["quad", "wing"]
    fresh = SCTTracker(TrackerConfig(predictor="cv", min_hits=1, report_lost=2), image_size=(640, 480))
    update_with_detections(fresh, sv.Detections(xyxy=xyxy, confidence=np.array([0.9, 0.8])))  # no class_id given
    out = update_with_detections(fresh, one)
    assert out.class_id.tolist() == [0, 5] and out.data["class_name"].tolist() == ["", "wing"]  # never negative
    with pytest.raises(SctmotError, match="coasting must hold one flag per track: 1 flags for 2 tracks"):
        to_detections(np.zeros((2, 6)), [True])
