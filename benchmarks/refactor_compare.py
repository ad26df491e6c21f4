"""Compare two output folders of ``benchmarks/refactor_golden.sh``: identical numbers or a list of differences.

Text outputs (MOT files, tables) must match line by line; JSON files must be equal after dropping the fields that
are measured times, dates or machine names; safetensors files must hold the same tensors, bit for bit. Both
folders' own paths are replaced by ``OUT`` first, and NaN equals ``null`` (JSON has no NaN: sctmot writes undefined
figures as ``null``). A weights sidecar ``X.json`` next to ``X.safetensors`` (sctmot 0.1 kept provenance there; it is
in the file's metadata now) is reported, not counted. Differing text lines are printed.

Usage: python benchmarks/refactor_compare.py BEFORE AFTER
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

#: JSON keys whose values are wall-clock measurements or provenance, not results.
VOLATILE = {"ms_per_frame", "time_ratio", "date", "machine", "command", "seconds", "elapsed_s"}
#: stdout lines that carry times or paths rather than results.
VOLATILE_LINES = ("wrote ", "tracked ", "timed ")


def _strip(x, root: str):
    if isinstance(x, dict):
        return {k: _strip(v, root) for k, v in x.items() if k not in VOLATILE}
    if isinstance(x, list):
        return [_strip(v, root) for v in x]
    if isinstance(x, float) and math.isnan(x):
        return None
    if isinstance(x, str):
        return x.replace(root, "OUT")
    return x


def _tensors(path: Path) -> dict:
    from safetensors.numpy import load_file

    return load_file(str(path))


def compare(a: Path, b: Path) -> list[str]:
    diffs = []
    files_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    files_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    for rel in sorted(files_a ^ files_b):
        if rel.suffix == ".json" and rel.with_suffix(".safetensors") in files_a & files_b:
            print(f"note: {rel}: weights sidecar only in {'BEFORE' if rel in files_a else 'AFTER'} (not counted)")
            continue
        diffs.append(f"{rel}: only in {'BEFORE' if rel in files_a else 'AFTER'}")
    for rel in sorted(files_a & files_b):
        pa, pb = a / rel, b / rel
        if rel.suffix == ".json":
            if _strip(json.loads(pa.read_text()), str(a)) != _strip(json.loads(pb.read_text()), str(b)):
                diffs.append(f"{rel}: JSON differs")
        elif rel.suffix == ".safetensors":
            ta, tb = _tensors(pa), _tensors(pb)
            if ta.keys() != tb.keys() or any((ta[k] != tb[k]).any() for k in ta):
                diffs.append(f"{rel}: tensors differ")
        elif rel.suffix == ".ckpt":
            continue  # training checkpoints are pickles of the run state; the weights next to them are compared
        elif rel.suffix in (".txt", ".stdout", ".ini"):
            la = [x.replace(str(a), "OUT") for x in pa.read_text().splitlines() if not x.startswith(VOLATILE_LINES)]
            lb = [x.replace(str(b), "OUT") for x in pb.read_text().splitlines() if not x.startswith(VOLATILE_LINES)]
            if rel.name == "backend.stdout":  # the time columns of the table are measurements
                la, lb = ([_drop_time(x) for x in lines] for lines in (la, lb))
            if la != lb:
                changed = [(x, y) for x, y in zip(la, lb, strict=False) if x != y][:3]
                diffs.append(f"{rel}: text differs ({len(la)} vs {len(lb)} lines)")
                diffs += [f"    - {x}\n    + {y}" for x, y in changed]
        elif pa.read_bytes() != pb.read_bytes():
            diffs.append(f"{rel}: bytes differ")
    return diffs


def _drop_time(line: str) -> str:
    cells = line.split("|")
    return "|".join(cells[:-3]) if line.startswith("|") and len(cells) > 3 else line


def main() -> int:
    a, b = (Path(x) for x in sys.argv[1:3])
    diffs = compare(a, b)
    for d in diffs:
        print(d)
    n = sum(1 for p in a.rglob("*") if p.is_file())
    files = sum(1 for d in diffs if not d.startswith("    "))
    print(f"{n} files compared: {'identical' if not diffs else f'{files} differ'}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
