"""``sctmot demo``: the whole job on one clip with the bundled weights, every output a user gets.

Simulates one SynthSwarm clip (or replays one real ground-truth sequence as video), runs the online pipeline
(detector + SCT-MOT tracker) frame by frame, and writes into ``OUT``::

    data/<SEQ>/             the clip (MOTChallenge layout: img1/, gt/gt.txt, seqinfo.ini)
    <SEQ>.txt               tracker results (frame,id,x,y,w,h,score,-1,-1,-1)
    <SEQ>.mp4               the annotated video (boxes, ids, trails, coasting tracks)
    metrics.json            HOTA, DetA, AssA, MOTA, IDF1, IDSW, FP, FN against the clip's ground truth
    sheet.png               six annotated frames

Example (about 30 s on 2 cores)::

    sctmot demo --out runs/demo
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["DemoResult", "run_demo"]


@dataclass
class DemoResult:
    """The files :func:`run_demo` wrote, its scores and the pipeline's speed."""

    sequence: Path
    results: Path
    video: Path
    metrics: Path
    sheet: Path
    scores: dict
    frames: int
    fps: float


def run_demo(
    out: str | Path,
    replay: str | Path | None = None,
    seed: int = 0,
    frames: int = 150,
    config=None,
    progress: bool = True,
) -> DemoResult:
    """Simulate (or replay) one clip, track it, score it and draw it (see the module docstring).

    Args:
        out: output folder.
        replay: a MOT ground-truth sequence folder, or a root of them (its first sequence), to render as video
            instead of a simulated swarm (e.g. a UAVSwarm annotation sequence).
        seed: simulator / rendering seed.
        frames: frames of the simulated clip (a replay keeps its sequence's length).
        config: a :class:`~sctmot.pipeline.PipelineConfig` (default: the bundled weights and defaults).
        progress: progress bars.
    """
    from sctmot.eval.mot_metrics import evaluate_tables
    from sctmot.io.frames import MotSequenceSource
    from sctmot.io.mot import discover_sequences, read_results
    from sctmot.io.report import check_output_dir, check_output_file, write_json
    from sctmot.pipeline import Pipeline, track_source
    from sctmot.viz.preview import write_sheet

    out = check_output_dir(out)
    for name in ("metrics.json", "sheet.png"):  # the clip's .txt and .mp4 are checked once it is named
        check_output_file(out / name, "--out")
    data = out / "data"
    if replay is not None:
        from sctmot.sim.replay import replay_dataset

        first = discover_sequences(replay)[0]
        seq_dir = replay_dataset(first.path, data, seed=seed, progress=progress)[0]
    else:
        from sctmot.sim import simulate_dataset

        seq_dir = simulate_dataset(data, "synthswarm", seed, sequences=1, frames=frames, splits=("test",),
                                   progress=progress)[0]  # fmt: skip
    seq = discover_sequences(seq_dir)[0]
    n = seq.info.seq_length
    picks = set(np.linspace(1, n, 6).round().astype(int).tolist())
    sheet: list[np.ndarray] = []

    def keep(result, image: np.ndarray) -> None:
        if result.frame in picks:
            sheet.append(image)

    pipe = Pipeline(config)
    summary = track_source(pipe, MotSequenceSource(seq.path), seq.name, out, True, progress, keep)
    scores = evaluate_tables({seq.name: (seq.load_gt(), seq.info)}, {seq.name: read_results(summary.results, seq.info)})
    metrics = write_json(out / "metrics.json", {"sequence": seq.name, "frames": summary.frames, "fps": summary.fps,
                                                **scores})  # fmt: skip
    sheet_path = write_sheet(sheet, out / "sheet.png")
    assert summary.video is not None
    return DemoResult(
        seq.path, summary.results, summary.video, metrics, sheet_path, scores, summary.frames, summary.fps
    )
