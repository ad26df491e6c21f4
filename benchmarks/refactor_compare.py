"""Compare two output folders of ``benchmarks/refactor_golden.sh``: identical numbers or a list of differences.

Text outputs (MOT files, tables) must match line by line; JSON files must be equal after dropping the fields that
are measured times, dates or machine names; safetensors files must hold the same tensors, bit for bit.

Usage: python benchmarks/refactor_compare.py BEFORE AFTER
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

#: JSON keys whose values are wall-clock measurements or provenance, not results.
VOLATILE = {"ms_per_frame", "time_ratio", "date", "machine", "command", "seconds", "elapsed_s"}
#: stdout lines that carry times or paths rather than results.
VOLATILE_LINES = ("wrote ", "tracked ", "timed ")


def _strip(x):
    if isinstance(x, dict):
        return {k: _strip(v) for k, v in x.items() if k not in VOLATILE}
    if isinstance(x, list):
        return [_strip(v) for v in x]
    return x


def _tensors(path: Path) -> dict:
    from safetensors.numpy import load_file

    return load_file(str(path))


def compare(a: Path, b: Path) -> list[str]:
    diffs = []
    files_a = {p.relative_to(a) for p in a.rglob("*") if p.is_file()}
    files_b = {p.relative_to(b) for p in b.rglob("*") if p.is_file()}
    for rel in sorted(files_a ^ files_b):
        diffs.append(f"{rel}: only in {'BEFORE' if rel in files_a else 'AFTER'}")
    for rel in sorted(files_a & files_b):
        pa, pb = a / rel, b / rel
        if rel.suffix == ".json":
            if _strip(json.loads(pa.read_text())) != _strip(json.loads(pb.read_text())):
                diffs.append(f"{rel}: JSON differs")
        elif rel.suffix == ".safetensors":
            ta, tb = _tensors(pa), _tensors(pb)
            if ta.keys() != tb.keys() or any((ta[k] != tb[k]).any() for k in ta):
                diffs.append(f"{rel}: tensors differ")
        elif rel.suffix == ".ckpt":
            continue  # training checkpoints are pickles of the run state; the weights next to them are compared
        elif rel.suffix in (".txt", ".stdout", ".ini"):
            la = [x for x in pa.read_text().splitlines() if not x.startswith(VOLATILE_LINES)]
            lb = [x for x in pb.read_text().splitlines() if not x.startswith(VOLATILE_LINES)]
            if rel.name == "backend.stdout":  # the time columns of the table are measurements
                la, lb = ([_drop_time(x) for x in lines] for lines in (la, lb))
            if la != lb:
                diffs.append(f"{rel}: text differs")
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
    print(f"{n} files compared: {'identical' if not diffs else f'{len(diffs)} difference(s)'}")
    return 1 if diffs else 0


if __name__ == "__main__":
    sys.exit(main())
