"""Summary of ``benchmarks/unseen_draws.sh``: per tracker, HOTA / IDF1 / IDSW on each unseen SynthSwarm draw.

Usage: python benchmarks/unseen_draws_summary.py OUT [--json SUMMARY.json]

Reads ``OUT/bench-s<seed>.json`` (``sctmot bench pipeline --json``) and prints a Markdown table: per tracker row,
each seed's HOTA, the mean HOTA, IDF1 and MOTA, the IDSW summed over the seeds; then, per seed, the sctmot row's
HOTA lead over the best other tracker (sctmot+* rows excluded: they share its association).
"""

from __future__ import annotations

import argparse
import json
import re
from pathlib import Path

from sctmot.io.report import Column, format_table, write_json


def summarise(out: Path) -> dict[str, object]:
    """``{"seeds", "rows": [{tracker, HOTA_per_seed, HOTA, IDF1, MOTA, IDSW}], "lead": {seed: (HOTA lead, best)}}``."""
    runs: dict[int, list[dict]] = {}
    for f in sorted(out.glob("bench-s*.json")):
        m = re.fullmatch(r"bench-s(\d+)\.json", f.name)
        if m is not None:
            runs[int(m.group(1))] = json.loads(f.read_text())["rows"]
    if not runs:
        raise SystemExit(f"{out}: no bench-s<seed>.json")
    seeds = sorted(runs)
    trackers = [r["tracker"] for r in runs[seeds[0]]]
    rows = []
    for name in trackers:
        per = [next((r for r in runs[s] if r["tracker"] == name), None) for s in seeds]
        if any(p is None for p in per):
            continue
        rows.append(
            {
                "tracker": name,
                "HOTA_per_seed": [p["HOTA"] for p in per],
                **{k: sum(p[k] for p in per) / len(per) for k in ("HOTA", "IDF1", "MOTA")},
                "IDSW": sum(p["IDSW"] for p in per),
            }
        )
    lead = {}
    for s in seeds:
        ours = next((r for r in runs[s] if r["tracker"] == "sctmot"), None)
        others = [r for r in runs[s] if not r["tracker"].startswith("sctmot")]
        if ours is not None and others:
            best = max(others, key=lambda r: r["HOTA"])
            lead[s] = (ours["HOTA"] - best["HOTA"], best["tracker"])
    return {"seeds": seeds, "rows": rows, "lead": lead}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    summary = summarise(args.out)
    seeds = summary["seeds"]
    cols = [Column("tracker", "tracker", 16, "", "<")]
    cols += [Column(f"s{s}", f"HOTA s{s}", 9) for s in seeds]
    cols += [Column(k, f"{k} mean", 10) for k in ("HOTA", "IDF1", "MOTA")] + [Column("IDSW", "IDSW sum", 9, "d")]
    table = [{**r, **{f"s{s}": v for s, v in zip(seeds, r["HOTA_per_seed"], strict=True)}} for r in summary["rows"]]
    print(format_table(table, cols, markdown=True))
    for s, (gap, best) in summary["lead"].items():
        print(f"seed {s}: sctmot HOTA {gap:+.2f} over the best other tracker ({best})")
    if args.json is not None:
        write_json(args.json, summary)


if __name__ == "__main__":
    main()
