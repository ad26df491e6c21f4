"""Summary of ``benchmarks/backend_seeds.sh``: per tracker row and preset, HOTA / IDF1 / IDSW over the seeds.

Usage: python benchmarks/backend_seeds_summary.py OUT [--json SUMMARY.json]

Reads ``OUT/bench-<preset>-s<seed>.json`` (``sctmot bench backend --json``) and prints a Markdown table: the
mean HOTA with each seed's value, the mean IDF1, the IDSW summed over the seeds.
"""

from __future__ import annotations

import argparse
import json
import re
from collections import defaultdict
from pathlib import Path

PRESETS = ("easy", "medium", "hard")


def _preset_order(name: str) -> tuple[int, str]:
    """The named presets in their order, then any other perturbation (a YAML file's stem) by name."""
    return (PRESETS.index(name), "") if name in PRESETS else (len(PRESETS), name)


def summarise(out: Path) -> dict[str, dict[str, dict[str, object]]]:
    """``{tracker: {preset: {"seeds", "HOTA", "HOTA_per_seed", "IDF1", "IDSW"}}}`` from the bench JSONs."""
    runs: dict[tuple[str, str], list[tuple[int, dict]]] = defaultdict(list)
    for f in sorted(out.glob("bench-*-s*.json")):
        m = re.fullmatch(r"bench-(.+)-s(\d+)\.json", f.name)
        if m is None:
            continue
        for row in json.loads(f.read_text())["rows"]:
            runs[(row["tracker"], m.group(1))].append((int(m.group(2)), row))
    if not runs:
        raise SystemExit(f"{out}: no bench-<preset>-s<seed>.json files")
    table: dict[str, dict[str, dict[str, object]]] = defaultdict(dict)
    for (tracker, preset), rows in runs.items():
        rows.sort(key=lambda r: r[0])
        hota = [r["HOTA"] for _, r in rows]
        table[tracker][preset] = {
            "seeds": [s for s, _ in rows],
            "HOTA": sum(hota) / len(hota),
            "HOTA_per_seed": hota,
            "IDF1": sum(r["IDF1"] for _, r in rows) / len(rows),
            "IDSW": sum(r["IDSW"] for _, r in rows),
        }
    return dict(table)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--json", type=Path, default=None)
    args = ap.parse_args()
    table = summarise(args.out)
    print("| tracker | preset | seeds | HOTA (mean) | HOTA per seed | IDF1 (mean) | IDSW (sum) |")
    print("|---|---|---|---:|---|---:|---:|")
    for tracker, per in table.items():
        for preset in sorted(per, key=_preset_order):
            r = per[preset]
            seeds = ",".join(map(str, r["seeds"]))
            each = " / ".join(f"{h:.2f}" for h in r["HOTA_per_seed"])
            print(f"| {tracker} | {preset} | {seeds} | {r['HOTA']:.2f} | {each} | {r['IDF1']:.2f} | {r['IDSW']} |")
    if args.json:
        args.json.write_text(json.dumps(table, indent=2))


if __name__ == "__main__":
    main()
