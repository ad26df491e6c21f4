"""The paper's Table 7 protocol on one detector: the full pipeline against every baseline tracker on the same
detector's output, with the pipeline's speed next to the detector's alone.

1. The detector runs once over every scored sequence (and, with ``tune_on``, over the training sequences); the
   time inside its forward passes (letterbox, network, NMS) is the detector-only time.
2. Every tracker of ``trackers`` runs on those detections (:func:`sctmot.bench.backend.run_backend`): HOTA, MOTA,
   IDF1, IDSW, ..., default and, with ``tune_on``, tuned on the training sequences' detector output.
3. Pipeline frames/s = frames / (detector time + the sctmot row's tracker time), both measured in this run; the
   ratio to detector-only frames/s says what tracking costs on top of detection. The sctmot rows track as the
   pipeline does, with its camera-motion compensation and, when the config names one, its appearance branch (both
   timed with the tracker); the baselines track without. The sum is the frame-after-frame cost: ``sctmot track``
   detects the next frame while tracking this one (``PipelineConfig.overlap``), which only
   ``benchmarks/pipeline_speed.py`` times.

Every model runs on the PyTorch back-end here, whatever the config's ``backend`` (the baselines' trackers are
PyTorch and NumPy too); ``benchmarks/pipeline_speed.py`` times the real ``Pipeline`` per back-end.

Example::

    sctmot bench pipeline --data data/synthswarm/test --tune-on data/synthswarm/train --json runs/table7.json
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sctmot.bench import DEFAULT_TRACKERS
from sctmot.bench.backend import BackendReport, pick_sequences, run_backend
from sctmot.bench.timer import Stopwatch
from sctmot.io.mot import write_det
from sctmot.io.splits import select_split, with_images
from sctmot.pipeline import PipelineConfig, detect_frames, load_branch, tracker_config
from sctmot.tracking import TrackerConfig

__all__ = ["PipelineBenchReport", "run_pipeline_bench"]


@dataclass
class PipelineBenchReport:
    """The tracker table on detector output and the speed figures of :func:`run_pipeline_bench`."""

    backend: BackendReport
    detector: str
    frames: int
    detector_seconds: float

    @property
    def detector_fps(self) -> float:
        return self.frames / max(self.detector_seconds, 1e-9)

    def pipeline_fps(self, label: str = "sctmot") -> float | None:
        """Frames/s of detector + the tracker of row ``label`` (None when there is no such row)."""
        row = next((r for r in self.backend.rows if r["tracker"] == label), None)
        if row is None:
            return None
        return self.frames / (self.detector_seconds + row["ms_per_frame"] * self.frames / 1000)

    def to_json(self) -> dict[str, Any]:
        fps = self.pipeline_fps()
        return {
            **self.backend.to_json(),
            "detector": self.detector,
            "detector_fps": self.detector_fps,
            "pipeline_fps": fps,
            "pipeline_to_detector": None if fps is None else fps / self.detector_fps,
        }

    def format(self) -> str:
        fps = self.pipeline_fps()
        speed = f"detector alone {self.detector_fps:.1f} frames/s"
        if fps is not None:
            speed += f"; pipeline (detector + sctmot) {fps:.1f} frames/s = {fps / self.detector_fps:.2f}x detector"
        return f"{self.backend.format()}\n{speed} ({self.detector}, batch 1, this run)"


def _detect(detector, seqs, out_dir: Path, min_score: float, progress: bool) -> tuple[int, float]:
    """Detection files of ``seqs`` in ``out_dir``; returns (frames, seconds inside the detector)."""
    from tqdm import tqdm

    from sctmot.io.frames import MotSequenceSource

    sw = Stopwatch()

    class Timed:
        uses_priors = False

        def detect(self, image, priors=None):
            with sw:
                return detector.detect(image, priors)

    frames = 0
    for seq in tqdm(seqs, desc="detect", unit="seq", disable=not progress):
        src = MotSequenceSource(seq.path)
        write_det(detect_frames(Timed(), src, 1, min_score), out_dir / f"{seq.name}.txt")
        frames += len(src)
    return frames, sw.seconds


def run_pipeline_bench(
    data: Path,
    out_dir: Path,
    split: str = "all",
    trackers: str = DEFAULT_TRACKERS,
    config: PipelineConfig | None = None,
    tune_on: Path | None = None,
    tune_seqs: int = 8,
    progress: bool = True,
) -> PipelineBenchReport:
    """Run the protocol of the module docstring; detection files go to ``out_dir/det`` (and ``out_dir/det-tune``).

    Args:
        data: root of the scored sequences (with images and gt), e.g. ``data/synthswarm/test``.
        out_dir: where the detection files are written.
        split: named split of ``data``.
        trackers: tracker specs (:func:`sctmot.bench.backend.parse_trackers`).
        config: the detector and the sctmot rows' tracker settings.
        tune_on: root of training sequences with images: adds tuned rows, searched on its detector output.
        tune_seqs: training sequences used for tuning (evenly spread).
    """
    from sctmot.detectors import build_detector
    from sctmot.io.mot import discover_sequences

    cfg = config or PipelineConfig()
    seqs = with_images(select_split(discover_sequences(data), split), "the detector runs on frames", every=True)
    detector = build_detector(cfg.detector, cfg.input_size)
    det_dir = Path(out_dir) / "det"
    frames, seconds = _detect(detector, seqs, det_dir, cfg.min_score, progress)
    tune_dir = None
    if tune_on is not None:
        train = with_images(discover_sequences(tune_on), "tuning runs the detector on frames")
        pick = pick_sequences(train, tune_seqs)
        tune_dir = Path(out_dir) / "det-tune"
        _detect(detector, pick, tune_dir, cfg.min_score, progress)
    branch = load_branch(cfg.appearance)
    backend = run_backend(
        data, det_dir, trackers, split, tracker_config(cfg.tracker or TrackerConfig(), branch), tune_on=tune_on,
        tune_seqs=tune_seqs, progress=progress, tune_detections=tune_dir, cmc=cfg.cmc, appearance=branch,
    )  # fmt: skip
    return PipelineBenchReport(backend, str(cfg.detector), frames, seconds)
