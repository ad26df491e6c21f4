"""The online pipeline: live tracking equals detect + track on files, every source kind, video out, demo."""

from __future__ import annotations

import dataclasses
import re
import threading
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch

from sctmot.cli import main
from sctmot.errors import SctmotError
from sctmot.io import discover_sequences, read_results
from sctmot.io.frames import FrameSource, ImageFolderSource, MotSequenceSource, VideoSource
from sctmot.pipeline import Pipeline, PipelineConfig, load_pipeline_config, track_source
from sctmot.sim import simulate_dataset
from sctmot.tracking import SCTTracker, TrackerConfig

CV = PipelineConfig(tracker=TrackerConfig(predictor="cv"))  # no weights file needed for the tracker


@pytest.fixture(scope="module")
def clip(tmp_path_factory) -> Path:
    """One 24-frame mini clip (320x192) with images and gt."""
    root = tmp_path_factory.mktemp("clip")
    return simulate_dataset(root, "mini", seed=4, sequences=1, frames=24)[0]


@pytest.fixture(scope="module")
def pipe() -> Pipeline:
    return Pipeline(CV)


def _video_and_pngs(clip: Path, out: Path) -> tuple[Path, Path]:
    """The clip as an mp4 and, decoded from that mp4, as a folder of lossless PNGs (the same pixels)."""
    src = MotSequenceSource(clip)
    first = next(iter(src))[1]
    video = out / "clip.mp4"
    writer = cv2.VideoWriter(str(video), cv2.VideoWriter_fourcc(*"mp4v"), 30, (first.shape[1], first.shape[0]))
    for _, img in src:
        writer.write(img)
    writer.release()
    folder = out / "pngs"
    folder.mkdir()
    for f, img in VideoSource(video):
        cv2.imwrite(str(folder / f"{f:06d}.png"), img)
    return video, folder


def test_a_video_and_its_frames_as_images_give_identical_tracks(clip, pipe, tmp_path):
    video, folder = _video_and_pngs(clip, tmp_path)
    a = [o.tracks for o in pipe.run(video)]
    b = [o.tracks for o in pipe.run(folder)]  # run() resets: ids restart at 1
    assert len(a) == len(b) == 24 and any(len(t) for t in a)
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))


def test_live_tracking_equals_detect_then_track_on_the_files(clip, tmp_path):
    root = clip.parent
    common = ["--predictor", "cv"]
    main(["track", str(root), "--out", str(tmp_path / "live"), *common])
    main(["detect", "--seqs", str(root), "--out", str(tmp_path / "det"), "--batch", "1"])
    main(["track", "--seqs", str(root), "--detections", str(tmp_path / "det"), "--out", str(tmp_path / "pub"), *common])
    live = (tmp_path / "live" / f"{clip.name}.txt").read_text()
    assert live and live == (tmp_path / "pub" / f"{clip.name}.txt").read_text()


def test_save_video_writes_every_frame_and_the_results(clip, pipe, tmp_path):
    s = track_source(pipe, MotSequenceSource(clip), "c", tmp_path, save_video=True, progress=False)
    cap = cv2.VideoCapture(str(s.video))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == s.frames == 24
    info = discover_sequences(clip)[0].info
    assert len(read_results(s.results, info)) > 0 and s.tracks > 0


class _Breaks(FrameSource):
    """A source whose decoder fails after ``k`` frames."""

    def __init__(self, inner: FrameSource, k: int) -> None:
        self.inner, self.k, self.path = inner, k, inner.path

    def __len__(self) -> int:
        return len(self.inner)

    def __iter__(self):
        for f, img in self.inner:
            if f > self.k:
                raise SctmotError(f"frame {f}: cannot decode")
            yield f, img


def test_a_failure_mid_video_leaves_the_results_of_the_frames_done(clip, pipe, tmp_path):
    with pytest.raises(SctmotError, match="frame 11"):
        track_source(pipe, _Breaks(MotSequenceSource(clip), 10), "c", tmp_path, progress=False)
    info = discover_sequences(clip)[0].info
    res = read_results(tmp_path / "c.txt", info)  # a valid file
    assert len(res) and res.frame.max() <= 10


@pytest.mark.parametrize("overlap", [True, False])
def test_every_frame_before_a_failure_is_tracked_and_handed_on(clip, overlap):
    pipe = Pipeline(dataclasses.replace(CV, overlap=overlap))
    done = []
    with pytest.raises(SctmotError, match="frame 11: cannot decode"):
        for out in pipe.run(_Breaks(MotSequenceSource(clip), 10)):
            done.append(out.frame)
    assert done == list(range(1, 11))  # the look-ahead's frame 10 is finished before the error surfaces


class _Recording:
    """A callable detector that notes which thread ran it (boxes from the bundled detector)."""

    def __init__(self, detector) -> None:
        self.detector, self.threads = detector, set()

    def __call__(self, image: np.ndarray):
        self.threads.add(threading.current_thread().name)
        return self.detector.detect(image)


def test_overlap_detects_in_a_second_thread_with_the_same_results(clip, pipe):
    serial = [pipe.step(img, f) for f, img in (pipe.reset() or MotSequenceSource(clip))]
    rec = _Recording(pipe.detector)
    overlapped = Pipeline(CV, detector=rec)
    out = list(overlapped.run(clip))
    assert {t.split("_")[0] for t in rec.threads} == {"sctmot-detect"}
    assert [o.frame for o in out] == [o.frame for o in serial] == list(range(1, 25))
    for a, b in zip(serial, out, strict=True):
        assert np.array_equal(a.tracks, b.tracks) and np.array_equal(a.detections, b.detections)
    rec.threads.clear()
    off = Pipeline(dataclasses.replace(CV, overlap=False), detector=rec)
    assert all(np.array_equal(a.tracks, b.tracks) for a, b in zip(serial, off.run(clip), strict=True))
    assert rec.threads == {threading.current_thread().name}


def _detect_threads() -> list[threading.Thread]:
    return [t for t in threading.enumerate() if t.name.startswith("sctmot-detect")]


def test_a_run_stopped_early_leaves_the_pipeline_usable(clip, pipe):
    first = pipe.run(clip)
    next(first)
    assert _detect_threads()
    first.close()  # the caller breaks out of its loop: the look-ahead thread is joined
    assert not _detect_threads()
    assert len(list(pipe.run(clip))) == 24


def test_frame_numbers_are_read_as_step_reads_them(clip, pipe):
    images = [img for _, img in MotSequenceSource(clip)][:6]
    given = [np.int64(1), 2.0, None, "4", None, 6]  # None: the previous + 1
    out = list(pipe.run(zip(given, images, strict=True)))
    assert [o.frame for o in out] == list(range(1, 7)) and all(type(o.frame) is int for o in out)
    assert all(len(o.table()) == len(o.tracks) for o in out)


def test_a_source_that_refills_one_buffer_is_an_error_not_wrong_tracks(clip, pipe):
    buf = np.zeros_like(next(iter(MotSequenceSource(clip)))[1])

    def refilled():
        for f, img in MotSequenceSource(clip):
            buf[:] = img
            yield f, buf

    with pytest.raises(SctmotError, match="frame 2: the source handed back the previous frame's image buffer"):
        list(pipe.run(refilled()))
    serial = Pipeline(dataclasses.replace(CV, overlap=False))
    assert len(list(serial.run(refilled()))) == 24  # frame after frame a refilled buffer is fine


def test_a_detector_error_ends_the_run_after_the_frames_before(clip, pipe):
    def detect(image):
        detect.calls += 1
        if detect.calls == 4:
            raise SctmotError("detector failed on frame 4")
        return pipe.detector.detect(image)

    detect.calls = 0
    done = []
    with pytest.raises(SctmotError, match="detector failed on frame 4"):
        for out in Pipeline(CV, detector=detect).run(clip):
            done.append(out.frame)
    assert done == [1, 2, 3]


def test_the_detection_thread_runs_in_the_callers_grad_mode(clip, pipe):
    modes = set()

    def detect(image):
        modes.add(torch.is_grad_enabled())
        return pipe.detector.detect(image)

    with torch.no_grad():
        list(Pipeline(CV, detector=detect).run(clip))
    assert modes == {False}


def test_a_camera_index_is_opened_as_a_camera(pipe):
    with pytest.raises(SctmotError, match="camera"):
        list(pipe.run(97))  # no such camera: one error, not "'int' object is not iterable"


def test_a_frame_of_another_size_mid_run_ends_it_after_the_frames_before(pipe):
    frames = [(1, np.zeros((96, 160, 3), np.uint8)), (2, np.zeros((96, 160, 3), np.uint8)),
              (3, np.zeros((96, 128, 3), np.uint8))]  # fmt: skip
    done = []
    with pytest.raises(SctmotError, match="frame 3: size 128x96 differs"):
        for out in pipe.run(frames):
            done.append(out.frame)
    assert done == [1, 2]


def test_reset_between_sources_restarts_ids(clip, pipe):
    first = [o.tracks for o in pipe.run(clip)]
    again = [o.tracks for o in pipe.run(ImageFolderSource(clip / "img1"))]
    assert all(np.array_equal(x, y) for x, y in zip(first, again, strict=True))


def test_a_frame_of_another_size_is_an_error(pipe):
    pipe.reset()
    pipe.step(np.zeros((96, 160, 3), np.uint8))
    with pytest.raises(SctmotError, match="frame 2: size 128x96 differs"):
        pipe.step(np.zeros((96, 128, 3), np.uint8))


def test_the_tracker_requires_the_frame_size():
    trk = SCTTracker(TrackerConfig(predictor="cv"))
    with pytest.raises(SctmotError, match="needs the frames' size"):
        trk.update(np.array([[1.0, 1, 5, 5, 0.9]]))
    with pytest.raises(SctmotError, match="must be positive"):
        trk.reset((0, 0))
    trk.reset((64, 48))
    assert trk.update(np.array([[1.0, 1, 5, 5, 0.9]])).shape == (1, 6)


def test_tracker_predict_is_the_forecast_the_next_update_uses():
    trk = SCTTracker(TrackerConfig(predictor="cv", min_hits=1, smoothing=0.0), (200, 200))
    for f in range(3):
        trk.update(np.array([[10.0 + 4 * f, 10, 20 + 4 * f, 20, 0.9]]))
    ids, centres, sizes = trk.predict()
    assert ids.tolist() == [1] and centres.tolist() == [[27.0, 15.0]] and sizes.tolist() == [[10.0, 10.0]]
    out = trk.update(np.zeros((0, 5)))  # missed: reported at the predicted position, coasting
    assert out[:, :4].tolist() == [[22.0, 10.0, 32.0, 20.0]] and trk.coasting.tolist() == [True]


def test_pipeline_yaml_and_tracker_yaml_both_configure_track():
    assert load_pipeline_config("pipeline") == PipelineConfig()
    cfg = load_pipeline_config("tracker-raw", {"min_score": 0.2})
    assert cfg.tracker.smoothing == 0.0 and cfg.min_score == 0.2
    with pytest.raises(SctmotError, match="nope"):
        load_pipeline_config(None, {"nope": 1})


def test_demo_writes_every_file_it_promises(tmp_path, capsys):
    main(["demo", "--out", str(tmp_path / "d"), "--frames", "12"])
    out = tmp_path / "d"
    names = {p.name for p in out.iterdir()}
    assert {"SynthSwarm-test-001.txt", "SynthSwarm-test-001.mp4", "metrics.json", "sheet.png", "data"} <= names
    assert "COMBINED" in capsys.readouterr().out
    assert cv2.imread(str(out / "sheet.png")) is not None


def test_track_with_no_source_is_one_line_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:
        main(["track", "--out", str(tmp_path / "o")])
    assert exc.value.code == 2 and "no source given" in capsys.readouterr().err


def test_an_image_folder_with_mixed_sizes_is_an_error_naming_the_file_when_it_opens(tmp_path):
    """Found from the files' headers before any frame is tracked, so no earlier results file is replaced by a
    partial one (audit 5, DL1)."""
    cv2.imwrite(str(tmp_path / "a.png"), np.zeros((20, 30, 3), np.uint8))
    cv2.imwrite(str(tmp_path / "b.png"), np.zeros((20, 40, 3), np.uint8))
    with pytest.raises(SctmotError, match=r"b\.png: 40x20 differs from a\.png \(30x20\)"):
        ImageFolderSource(tmp_path)


def test_a_missing_camera_index_is_one_error():
    from sctmot.io.frames import open_frames

    with pytest.raises(SctmotError, match="camera 9: cannot open"):
        open_frames("9")


def test_the_pipeline_embeds_by_default_and_no_appearance_is_the_motion_only_tracker(clip, tmp_path):
    with_app = Pipeline(CV)
    assert with_app.appearance is not None  # the bundled appearance-synthswarm
    out_app = [o.tracks for o in with_app.run(MotSequenceSource(clip))]
    assert with_app.tracker.bank is not None and with_app.tracker.bank.embed_dim == 32
    motion = Pipeline(PipelineConfig(tracker=TrackerConfig(predictor="cv"), appearance=None))
    out_motion = [o.tracks for o in motion.run(MotSequenceSource(clip))]
    # --no-appearance on the command line is the same tracker
    main(["track", str(clip), "--out", str(tmp_path / "na"), "--predictor", "cv", "--no-appearance"])
    rows = read_results(tmp_path / "na" / f"{clip.name}.txt")
    assert len(rows) == sum(len(t) for t in out_motion)
    assert sum(len(t) for t in out_app) > 0


def test_tgstff_in_the_pipeline_gets_roi_histories_and_is_the_identity_until_trained(tmp_path):
    """The pipeline feeds TG-STFF frame t's forecast and the T recorded RoI features of each tracklet; an untrained
    TG-STFF (W_o2 = 0) gives exactly the unfused tracks; once W_o2 is non-zero the fused maps differ."""
    import torch

    from sctmot.models.detector import load_detector
    from sctmot.sim import simulate_dataset

    simulate_dataset(tmp_path, "mini", seed=2, sequences=1, frames=14)
    seq = discover_sequences(tmp_path)[0]
    plain = Pipeline(detector=load_detector("detector-nano-synthswarm", input_size=(320, 192)), appearance=None)
    fused_det = load_detector("detector-nano-synthswarm", input_size=(320, 192), fusion="tgstff",
                              fusion_kwargs={"history": 3})  # fmt: skip
    pipe = Pipeline(detector=fused_det, appearance=None)
    assert pipe.roi_history is not None
    seen = []
    fused_det.fusion.register_forward_hook(lambda m, a, out: seen.append((int(a[1].mask.sum()), a[0], out)))
    a = [o.tracks for o in plain.run(seq.path)]
    b = [o.tracks for o in pipe.run(seq.path)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    valid = [n for n, _, _ in seen]
    assert valid[:3] == [0, 0, 0] and max(valid) > 0  # fused from the frame after T = 3 recorded frames
    torch.nn.init.normal_(fused_det.fusion.levels[0].out2.weight, std=0.1)
    seen.clear()
    list(pipe.run(seq.path))
    n, feats, out = next(x for x in seen if x[0] > 0)
    assert not torch.equal(out[0], feats[0])


def test_fusion_none_runs_a_fused_detector_exactly_unfused(tmp_path):
    import torch

    from sctmot.models.detector import load_detector, save_detector
    from sctmot.models.fusion.tgstff import TGSTFF
    from sctmot.sim import simulate_dataset

    simulate_dataset(tmp_path, "mini", seed=2, sequences=1, frames=12)
    seq = discover_sequences(tmp_path)[0]
    fused = load_detector("detector-nano-synthswarm", input_size=(320, 192), fusion="tgstff",
                          fusion_kwargs={"history": 2})  # fmt: skip
    torch.nn.init.normal_(fused.fusion.levels[0].out2.weight, std=0.1)  # "trained": not the identity
    save_detector(fused, tmp_path / "fused.safetensors")
    base = PipelineConfig(detector=str(tmp_path / "fused.safetensors"), appearance=None)
    as_saved = Pipeline(base)
    assert isinstance(as_saved.detector.model.fusion, TGSTFF) and as_saved.roi_history is not None
    off = Pipeline(PipelineConfig(detector=str(tmp_path / "fused.safetensors"), appearance=None, fusion="none"))
    plain = Pipeline(PipelineConfig(detector="detector-nano-synthswarm", input_size=(320, 192), appearance=None))
    assert off.roi_history is None
    a = [o.tracks for o in off.run(seq.path)]
    b = [o.tracks for o in plain.run(seq.path)]
    assert all(np.array_equal(x, y) for x, y in zip(a, b, strict=True))
    with pytest.raises(SctmotError, match="only our detector"):
        Pipeline(PipelineConfig(appearance=None, fusion="tgstff"), detector=lambda img: (np.zeros((0, 4)), []))


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("overlap", "no", "overlap = 'no' must be true or false"),
        ("tracker", None, "tracker = None must be a TrackerConfig"),
        ("cmc", {"method": "none"}, "cmc = {'method': 'none'} must be a CMCConfig"),
        ("min_score", "0.5", "min_score = '0.5' must be a number"),
        ("threads", "2", "threads = '2' must be an integer"),
        ("detector", None, "detector = None must be a weights file"),
        ("appearance", "", "appearance = '' must be a weights file"),
    ],
)
def test_pipeline_config_fields_of_the_wrong_type_are_one_error(field, value, message):
    """Python-made configs are not typed by from_dict: "no" ran overlapped, None and dicts ended in an
    AttributeError inside (audit 5, SA2, API8, API9)."""
    from dataclasses import replace

    from sctmot import PipelineConfig

    with pytest.raises(SctmotError, match=re.escape(message)):
        replace(PipelineConfig(), **{field: value}).check()


def test_one_pipeline_runs_one_source_at_a_time_and_hands_on_the_bgr_image_it_tracked():
    """A second run() reset the first one's tracker under it ("frames must increase", or mixed tracks); reset()
    inside a run let the frame numbers carry on; with overlap off the raw grey image was handed on (audit 5,
    API13, API14, API17). A superseded run raises when resumed; the newer one, or a run after a failed one whose
    generator is still alive, runs."""
    from sctmot import Pipeline, PipelineConfig

    grey = [np.full((64, 96), 60, np.uint8) for _ in range(3)]
    for overlap in (False, True):
        pipe = Pipeline(PipelineConfig(appearance=None, overlap=overlap), detector=lambda im: (np.zeros((0, 4)), []))
        first = pipe.frames(grey)
        _, image = next(first)
        assert image.shape == (64, 96, 3)
        assert [out.frame for out in pipe.run(grey)] == [1, 2, 3]  # the newer run takes over
        with pytest.raises(SctmotError, match="this run\\(\\) was superseded"):
            next(first)
        stale = pipe.frames(grey)
        next(stale)
        pipe.reset()
        with pytest.raises(SctmotError, match="superseded"):
            next(stale)
        assert [out.frame for out in pipe.run(grey)] == [1, 2, 3]


def test_an_appearance_object_without_the_config_the_tracker_needs_is_a_type_error():
    """An object with embed() but no config ended in an AttributeError inside (audit 5, API7)."""
    from sctmot import Pipeline, PipelineConfig

    class Embedder:
        def embed(self, image, boxes):
            return np.zeros((len(boxes), 4, 8), np.float32)

    with pytest.raises(TypeError, match="Embedder has embed\\(\\) but no config with parts, dim, posture_temperature"):
        Pipeline(PipelineConfig(appearance=None), appearance=Embedder())


def test_an_annotated_video_opencv_cannot_write_is_one_error(tmp_path):
    """--save-video on 1x1 frames raised supervision's RuntimeError after the first frame (audit 5, TB4)."""
    from sctmot.viz.annotate import TrackVideoWriter

    with pytest.raises(SctmotError, match="annotated video .*v.mp4: cannot write a 1x1 video"):
        TrackVideoWriter(tmp_path / "v.mp4", (1, 1), 30.0)


def test_a_pipeline_yaml_tracker_section_that_is_no_mapping_is_refused_beside_top_level_fields(tmp_path):
    from sctmot import load_pipeline_config

    (tmp_path / "c.yaml").write_text("predictor: kalman\ntracker: kalman\n")
    with pytest.raises(SctmotError, match="tracker: must be a mapping of tracker fields, got 'kalman'"):
        load_pipeline_config(tmp_path / "c.yaml")
    (tmp_path / "d.yaml").write_text("predictor: kalman\nmin_score: 0.2\n")
    cfg = load_pipeline_config(tmp_path / "d.yaml")  # tracker fields at the top are the tracker's, as with --set
    assert (cfg.tracker.predictor, cfg.min_score) == ("kalman", 0.2)
