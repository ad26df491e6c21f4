"""Camera-motion compensation by camera mode: HOTA / IDSW with and without it, and its cost per frame.

Tracks the same detections (a folder of MOT detection files, e.g. from ``sctmot detect``) of SynthSwarm sequences
with images, once per CMC method, and scores the results grouped by the camera mode each sequence records in its
``synthswarm.json`` (static, track, pan, zoom). Time: milliseconds per frame of the CMC estimate and of the tracker's
update, measured in the same run (one process, frames read before the clock starts per sequence).

Usage:
    python benchmarks/cmc_by_camera.py --seqs data/synthswarm/test --detections runs/cmc/det \\
        [--methods none,sparse,ecc] [--config tracker] [--per-sequence] [--json runs/cmc/cmc.json]
"""

from __future__ import annotations

import argparse
import json
from collections import defaultdict

from sctmot.bench.backend import TimedCMC, TimedTracker
from sctmot.bench.timer import Stopwatch
from sctmot.config import load_config, parse_overrides, with_overrides
from sctmot.eval.mot_metrics import evaluate_tables
from sctmot.io.frames import MotSequenceSource
from sctmot.io.mot import discover_sequences, read_sequence_detections
from sctmot.io.report import Column, format_table, write_json
from sctmot.tracking import SCTTracker, TrackerConfig
from sctmot.tracking.cmc import CMCConfig
from sctmot.tracking.sequence import frame_arrays, track_frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--seqs", required=True, help="Root of SynthSwarm sequences with images and synthswarm.json.")
    ap.add_argument("--detections", required=True, help="Folder of <SEQ>.txt detection files.")
    ap.add_argument("--methods", default="none,sparse,ecc")
    ap.add_argument("--config", default=None, help="TrackerConfig YAML or bundled name (default: the defaults).")
    ap.add_argument(
        "--cmc-set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="Override a CMCConfig field for every method but none (repeatable), e.g. quality=0.001.",
    )
    ap.add_argument("--per-sequence", action="store_true", help="Also one row per sequence (named MODE:SEQ).")
    ap.add_argument("--json", default=None)
    args = ap.parse_args()
    cfg = load_config(TrackerConfig, args.config)
    cmc_fields = parse_overrides(args.cmc_set, "--cmc-set")
    seqs = discover_sequences(args.seqs)
    dets = read_sequence_detections(seqs, args.detections)
    mode = {s.name: json.loads((s.path / "synthswarm.json").read_text())["camera"] for s in seqs}
    methods = [m for m in args.methods.split(",") if m]
    gts = {s.name: (s.load_gt(), s.info) for s in seqs}
    results: dict[str, dict] = {m: {} for m in methods}
    timing = {m: {"cmc": Stopwatch(), "tracker": Stopwatch()} for m in methods}
    failures = dict.fromkeys(methods, 0)
    for s in seqs:
        images = [img for _, img in MotSequenceSource(s.path)]
        for m in methods:
            tracker = TimedTracker(SCTTracker(cfg, (s.info.im_width, s.info.im_height)), timing[m]["tracker"])
            cmc = TimedCMC(with_overrides(CMCConfig(m), cmc_fields), timing[m]["cmc"]) if m != "none" else None
            per_frame = frame_arrays(dets[s.name], s.info.seq_length)
            results[m][s.name] = track_frames(tracker, per_frame, images=images, cmc=cmc)
            failures[m] += cmc.failures if cmc is not None else 0
    groups = defaultdict(list)
    for s in seqs:
        groups[mode[s.name]].append(s.name)
    groups["all"] = [s.name for s in seqs]
    if args.per_sequence:
        groups |= {f"{mode[s.name]}:{s.name}": [s.name] for s in seqs}
    rows = []
    for g, names in sorted(groups.items()):
        for m in methods:
            sc = evaluate_tables({n: gts[n] for n in names}, {n: results[m][n] for n in names})["combined"]
            rows.append({"camera": g, "sequences": len(names), "cmc": m, **{k: sc[k] for k in ("HOTA", "IDF1", "MOTA")},
                         "IDSW": sc["IDSW"]})  # fmt: skip
    frames = sum(s.info.seq_length for s in seqs)
    cost = {m: {k: 1000 * sw.seconds / frames for k, sw in timing[m].items()} for m in methods}
    width = 32 if args.per_sequence else 8
    cols = [Column("camera", width=width, fmt="", align="<"), Column("sequences", "seqs", 5, "d"),
            Column("cmc", width=8, fmt="", align=">"), Column("HOTA"), Column("IDF1"), Column("MOTA"),
            Column("IDSW", width=6, fmt="d")]  # fmt: skip
    print(format_table(rows, cols))
    for m in methods:
        print(f"{m}: cmc {cost[m]['cmc']:.2f} ms/frame, tracker {cost[m]['tracker']:.2f} ms/frame, "
              f"failed estimates {failures[m]} of {frames} frames")  # fmt: skip
    if args.json:
        write_json(args.json, {"rows": rows, "ms_per_frame": cost, "failures": failures, "frames": frames,
                               "config": args.config, "cmc_set": cmc_fields, "seqs": args.seqs,
                               "detections": args.detections})  # fmt: skip


if __name__ == "__main__":
    main()
