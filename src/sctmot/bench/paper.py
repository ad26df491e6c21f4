"""``sctmot bench paper``: the paper's tables that this project can reproduce, from one command.

On the scored sequences (``data``, with images and gt), one detector pass (the bundled detector) feeds:

- **Table 7**, trackers on one detector: the pipeline's tracker against the baselines
  (:func:`~sctmot.bench.pipeline.run_pipeline_bench`; default settings; tuned rows: ``sctmot bench pipeline
  --tune-on``), with the pipeline's frames/s as a ratio to the detector's alone;
- **Table 4**, the motion model inside the tracker: SMTP, EqMotion, Kalman, constant velocity, same detections;
- **Table 3**, the window T inside the tracker: SMTP trained at T = 8 (bundled ``smtp``) and T = 16
  (``smtp-T16``);
- **Tables 5-6**, the fusion ablation (:mod:`sctmot.bench.fusion`): each ``fusion`` detector (``NAME=WEIGHTS``) in
  the whole pipeline on two bases, SCT-MOT's association and the general IoU base (``association=iou``). Without
  ``fusion``, the bundled stage-3 files of the default detector: the control ``identity`` (its head fine-tuned by
  stage 3 on the same clips, no fusion: the fair ``none``), IMA and TG-STFF, after the bundled detector itself.

Everything runs as measured in BENCHMARKS.md (torch back-end, the trackers' CPU time per frame in one process).
Writes ``OUT/paper.json`` (every row), ``OUT/paper.md`` (one markdown table per paper table) and ``OUT/paper.png``
(HOTA per row, a panel per table). ``quick``: a CI-sized run on two simulated 30-frame ``mini`` clips
(``OUT/quick-data``), two baselines, and the fusion tables with an untrained TG-STFF (the identity): it checks that
every table is produced, its numbers mean nothing.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sctmot.bench.backend import run_backend
from sctmot.bench.fusion import fusion_row
from sctmot.bench.pipeline import run_pipeline_bench
from sctmot.errors import SctmotError
from sctmot.io.mot import discover_sequences
from sctmot.io.splits import with_images
from sctmot.models.detector.weights import stage3_variants
from sctmot.pipeline import PipelineConfig, load_branch, tracker_config

__all__ = ["PaperReport", "run_paper_bench"]

T7_TRACKERS = "sctmot,bytetrack,ocsort,hybridsort,botsort,deepocsort,rf-bytetrack,rf-ocsort"
T4_TRACKERS = "sctmot+smtp,sctmot+eqmotion,sctmot+kalman,sctmot+cv"
WINDOWS = {"T = 8 (smtp)": "smtp", "T = 16 (smtp-T16)": "smtp-T16"}
COLUMNS = ("HOTA", "IDF1", "MOTA", "IDSW")


@dataclass
class PaperReport:
    """The tables of :func:`run_paper_bench`: ``tables[name]`` rows (dicts with a ``row`` label and the scores),
    ``notes[name]`` one line each (what was run, or why a table was skipped)."""

    tables: dict[str, list[dict[str, Any]]] = field(default_factory=dict)
    notes: dict[str, str] = field(default_factory=dict)

    def markdown(self) -> str:
        """One markdown table per paper table, each with its note."""
        out = []
        for name, rows in self.tables.items():
            out += [f"## {name}", "", self.notes.get(name, ""), ""]
            if rows:
                keys = ["row", *[k for k in COLUMNS if k in rows[0]], *[k for k in rows[0] if k.startswith("R<8")]]
                out += ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
                out += ["| " + " | ".join(_cell(r.get(k)) for k in keys) + " |" for r in rows]
                out.append("")
        return "\n".join(out)

    def write(self, out: Path) -> list[Path]:
        """``OUT/paper.json``, ``OUT/paper.md`` and ``OUT/paper.png``; returns the paths."""
        from sctmot.io.report import write_json

        out.mkdir(parents=True, exist_ok=True)
        md = out / "paper.md"
        md.write_text(self.markdown())
        return [write_json(out / "paper.json", {"tables": self.tables, "notes": self.notes}), md, self._plot(out)]

    def _plot(self, out: Path) -> Path:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        shown = {n: r for n, r in self.tables.items() if r}
        fig, axes = plt.subplots(1, max(len(shown), 1), figsize=(4.2 * max(len(shown), 1), 3.6), squeeze=False)
        for ax, (name, rows) in zip(axes[0], shown.items(), strict=False):
            ax.barh([r["row"] for r in rows][::-1], [r["HOTA"] for r in rows][::-1], color="tab:blue")
            ax.set_title(name, fontsize=9)
            ax.set_xlabel("HOTA")
            ax.tick_params(labelsize=7)
        fig.tight_layout()
        path = out / "paper.png"
        fig.savefig(path, dpi=110)
        plt.close(fig)
        return path


def run_paper_bench(
    data: Path | None,
    out: Path,
    fusion: dict[str, str] | None = None,
    quick: bool = False,
    progress: bool = True,
) -> PaperReport:
    """Run every table of the module docstring on ``data`` and write them under ``out`` (see the module docstring).

    Args:
        data: root of the scored sequences with images and gt (ignored with ``quick``).
        out: output folder (detections, the report files).
        fusion: fused detectors ``{name: weights}`` for Tables 5-6 (the bundled unfused detector is the ``none``
            row); default: the bundled stage-3 variants of the default detector
            (:func:`~sctmot.models.detector.weights.stage3_variants`).
        quick: the CI-sized smoke run.
        progress: tqdm bars.
    """
    out = Path(out)
    t7, t4 = T7_TRACKERS, T4_TRACKERS
    fusion_rows: dict[str, tuple[str, dict[str, Any]]] = {name: (w, {}) for name, w in (fusion or {}).items()}
    if not fusion_rows:  # the bundled stage-3 variants of the default detector
        fusion_rows = {n: (w, {}) for n, w in stage3_variants(PipelineConfig().detector).items()}
    if quick:
        from sctmot.sim import simulate_dataset

        data = out / "quick-data"
        if not data.is_dir():
            simulate_dataset(data, "mini", seed=0, sequences=2, frames=30)
        t7, t4 = "sctmot,bytetrack", "sctmot+smtp,sctmot+kalman"
    assert data is not None
    seqs = with_images(discover_sequences(data), "the detector runs on frames", every=True)
    if not any(len(s.load_gt()) for s in seqs):  # Table 3's detection AP has nothing to average: it failed last
        raise SctmotError(f"{data}: every gt.txt is empty; the tables score against ground-truth boxes")
    report = PaperReport()
    cfg = PipelineConfig()
    branch = load_branch(cfg.appearance)
    tracker_cfg = tracker_config(cfg.tracker, branch)

    p7 = run_pipeline_bench(Path(data), out / "det-pipeline", trackers=t7, config=cfg, progress=progress)
    report.tables["Table 7: trackers on one detector"] = _rows(p7.backend.rows)
    ratio = p7.pipeline_fps() / p7.detector_fps if p7.pipeline_fps() else float("nan")
    report.notes["Table 7: trackers on one detector"] = (
        f"{len(seqs)} sequences, {p7.frames} frames, default settings; detector alone {p7.detector_fps:.1f} "
        f"frames/s, pipeline {ratio:.2f}x of it (torch back-end, this run)"
    )
    det_dir = out / "det-pipeline" / "det"
    same = {"config": tracker_cfg, "cmc": cfg.cmc, "appearance": branch, "progress": progress}
    t4_rows = run_backend(Path(data), det_dir, t4, **same).rows
    report.tables["Table 4: motion model in the tracker"] = _rows(t4_rows)
    report.notes["Table 4: motion model in the tracker"] = "the pipeline's tracker, same detections, one predictor each"
    t3 = []
    for label, weights in WINDOWS.items():
        row = run_backend(Path(data), det_dir, "sctmot", weights={"smtp": weights}, **same).rows[0]
        t3.append({**row, "tracker": label})
    report.tables["Table 3: window T in the tracker"] = _rows(t3)
    report.notes["Table 3: window T in the tracker"] = "SMTP trained at each T (the bundled files), same detections"
    for base, overrides in (("SCT-MOT association", {}), ("IoU base", {"tracker.association": "iou"})):
        name = f"Tables 5-6: fusion ablation, {base}"
        if not fusion_rows:
            report.tables[name] = []
            report.notes[name] = "skipped: no fused detector given (--fusion NAME=WEIGHTS) or bundled"
            continue
        rows = [{**fusion_row(cfg.detector, seqs, overrides), "tracker": "none"}]
        for label, (weights, extra) in fusion_rows.items():
            rows.append({**fusion_row(weights, seqs, {**overrides, **extra}), "tracker": label})
        report.tables[name] = _rows(rows)
        report.notes[name] = "the whole online pipeline per detector (torch back-end); R<8: recall of UAVs < 8 px"
    report.write(out)
    return report


def _rows(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Rows with their label as ``row`` (the tracker spec or the detector name)."""
    return [{"row": r["tracker"], **{k: v for k, v in r.items() if k != "tracker"}} for r in rows]


def _cell(v: Any) -> str:
    if isinstance(v, float):
        return "nan" if v != v else f"{v:.2f}"
    return "" if v is None else str(v)
