"""The catalogue of bad input (#21): every user mistake in every verb is one ``error:`` line and exit 2, found
before the work starts (so nothing already on disk is touched), and never a traceback.

Each case is ``sctmot ARGS`` with ``{placeholders}`` for the inputs built once per module (small MOT sequences,
malformed files, YAML configs) and for a per-test output folder and JSON file that already exist: the test checks
that every file present before the run is byte-for-byte the same afterwards. The train verbs and ``export`` are
not here (their own tests cover them). A few edge inputs that must be accepted close the file.
"""

from __future__ import annotations

import importlib.util
import json
import os
from pathlib import Path

import pytest

from _tracking_helpers import linear_scene
from sctmot.errors import CorruptFrameWarning
from sctmot.io import MotTable, SeqInfo, read_results, write_det, write_gt, write_results, write_seqinfo
from test_pipeline_bad_input import _run

ROOT_USER = hasattr(os, "geteuid") and os.geteuid() == 0  # permission bits do not stop root


def _seq(root: Path, name: str, gt: MotTable, size: tuple[int, int] = (320, 240), length: int = 30) -> Path:
    seq = root / name
    write_seqinfo(SeqInfo(name, length, *size), seq / "seqinfo.ini")
    write_gt(gt, seq / "gt" / "gt.txt")
    return seq


def _det(gt: MotTable) -> MotTable:
    return MotTable.from_arrays(gt.frame, [-1] * len(gt), gt.boxes, [0.9] * len(gt))


@pytest.fixture(scope="module")
def inputs(tmp_path_factory) -> dict[str, str]:
    """Every input file of the catalogue, by placeholder name."""
    from sctmot.sim import simulate_dataset

    d = tmp_path_factory.mktemp("catalogue")
    gt_a = linear_scene([(40, 40), (200, 150)], [(2, 1), (-1, 1.5)], 30)
    gt_b = linear_scene([(60, 200), (250, 60)], [(3, -1), (-2, 2)], 30)
    p: dict[str, Path] = {}

    # good data: two gt sequences (with det/det.txt), their detections and results
    for name, gt in {"SYN-A": gt_a, "SYN-B": gt_b}.items():
        seq = _seq(d / "gt", name, gt)
        write_det(_det(gt), seq / "det" / "det.txt")
        write_det(_det(gt), d / "det" / f"{name}.txt")
        write_results(gt, d / "res" / f"{name}.txt")
    p |= {"gt": d / "gt", "det": d / "det", "res": d / "res", "seq": d / "gt" / "SYN-A"}
    simulate_dataset(d / "mini", preset="mini", seed=3, sequences=1, frames=3)  # frames for the image verbs
    p["mini"] = d / "mini"
    import shutil

    shutil.copytree(d / "mini" / "SynthSwarm-mini-001", d / "mini_size" / "SYN-A")  # seqinfo names another size
    ini = d / "mini_size" / "SYN-A" / "seqinfo.ini"
    ini.write_text(
        ini.read_text().replace("imWidth=320", "imWidth=640").replace("name=SynthSwarm-mini-001", "name=SYN-A")
    )
    p["mini_size"] = d / "mini_size"
    shutil.copytree(d / "mini" / "SynthSwarm-mini-001", d / "mini_ext" / "E")
    ini = d / "mini_ext" / "E" / "seqinfo.ini"
    ini.write_text(ini.read_text().replace("imExt=.jpg", "imExt=jpg"))
    p["mini_ext"] = d / "mini_ext"
    shutil.copytree(d / "mini" / "SynthSwarm-mini-001", d / "mix" / "SynthSwarm-mini-001")  # frames, and gt only:
    shutil.copytree(d / "gt" / "SYN-A", d / "mix" / "SYN-A")
    p["mix"] = d / "mix"
    shutil.copytree(d / "mini", d / "mini_egt")  # frames, every gt empty
    next((d / "mini_egt").glob("*/gt/gt.txt")).write_text("")
    p["mini_egt"] = d / "mini_egt"
    (d / "afile").write_text("a file, not a folder\n")
    p["afile"] = d / "afile"
    p["smtp"] = Path("smtp")  # the bundled SMTP weights, by name
    from safetensors import safe_open
    from safetensors.torch import load_file, save_file

    from sctmot.io.weights import resolve_weights

    bundled = resolve_weights("detector-nano-synthswarm")  # the same detector after a run that diverged: NaN
    with safe_open(str(bundled), "pt") as f:
        meta = f.metadata()
    nan = {k: v * float("nan") if v.is_floating_point() else v for k, v in load_file(str(bundled)).items()}
    save_file(nan, str(d / "det_nan.safetensors"), meta)
    p["w_nan"] = d / "det_nan.safetensors"

    # malformed MOT files: finite values whose corners overflow, NaN, zero width, duplicate ids
    good = (d / "det" / "SYN-A.txt").read_text()
    bad_rows = {
        "huge": "1,-1,1e308,10,1e308,10,0.9,-1,-1,-1\n",
        "nan": "1,-1,10,nan,10,10,0.9,-1,-1,-1\n",
        "zerow": "1,-1,10,10,0,10,0.9,-1,-1,-1\n",
        "score2": "1,-1,10,10,10,10,2.5,-1,-1,-1\n",
    }
    for key, row in bad_rows.items():
        (d / f"det_{key}").mkdir()
        (d / f"det_{key}" / "SYN-A.txt").write_text(good + row)
        (d / f"det_{key}" / "SYN-B.txt").write_text((d / "det" / "SYN-B.txt").read_text())
        p[f"det_{key}"] = d / f"det_{key}"
    res_good = (d / "res" / "SYN-A.txt").read_text()
    for key, row in {"huge": "2,9,-1e308,10,10,1e308,1,-1,-1,-1\n", "dup": res_good.splitlines()[0] + "\n"}.items():
        (d / f"res_{key}").mkdir()
        (d / f"res_{key}" / "SYN-A.txt").write_text(res_good + row)
        p[f"res_{key}"] = d / f"res_{key}"
    huge_gt = _seq(d / "gt_huge", "H", gt_a)
    (huge_gt / "gt" / "gt.txt").write_text("1,1,1e308,5,1e308,5,1,1,1\n")
    p["gt_huge"] = d / "gt_huge"

    # files that are not UTF-8, or carry a byte-order mark
    latin = _seq(d / "gt_latin_ini", "L", gt_a)
    (latin / "seqinfo.ini").write_bytes(b"[Sequence]\nname=L\xe9\nseqLength=30\nimWidth=320\nimHeight=240\n")
    p["gt_latin_ini"] = d / "gt_latin_ini"
    latin_gt = _seq(d / "gt_latin_gt", "L", gt_a)
    (latin_gt / "gt" / "gt.txt").write_bytes(b"1,1,10,10,5,5,1,1,1 # caf\xe9\n")
    p["gt_latin_gt"] = d / "gt_latin_gt"
    bom = _seq(d / "gt_bom", "SYN-A", gt_a)
    (bom / "seqinfo.ini").write_bytes(b"\xef\xbb\xbf" + (bom / "seqinfo.ini").read_bytes())
    (bom / "gt" / "gt.txt").write_bytes(b"\xef\xbb\xbf" + (bom / "gt" / "gt.txt").read_bytes())
    p["gt_bom"] = d / "gt_bom"
    zero_w = _seq(d / "gt_zero_w", "Z", gt_a)
    (zero_w / "seqinfo.ini").write_text("[Sequence]\nname=Z\nseqLength=30\nimWidth=0\nimHeight=240\n")
    p["gt_zero_w"] = d / "gt_zero_w"
    not_ini = _seq(d / "gt_not_ini", "N", gt_a)
    (not_ini / "seqinfo.ini").write_text("seqLength=30\n")
    p["gt_not_ini"] = d / "gt_not_ini"
    huge_len = _seq(d / "gt_huge_len", "SYN-A", gt_a)
    (huge_len / "seqinfo.ini").write_text(
        "[Sequence]\nname=SYN-A\nseqLength=99999999999999\nimWidth=320\nimHeight=240\n"
    )
    p["gt_huge_len"] = d / "gt_huge_len"
    lower = _seq(d / "gt_lower", "SYN-A", gt_a)
    (lower / "seqinfo.ini").write_text((lower / "seqinfo.ini").read_text().replace("[Sequence]", "[sequence]"))
    p["gt_lower"] = d / "gt_lower"

    # a sequence without gt boxes next to one with (the COMBINED row must stay the count-weighted one)
    _seq(d / "gt_empty", "SYN-A", gt_a)
    _seq(d / "gt_empty", "EMPTY", MotTable.empty())
    write_results(gt_a, d / "res_empty" / "SYN-A.txt")
    write_results(gt_b.select(gt_b.ids == 1), d / "res_empty" / "EMPTY.txt")  # 30 false positives
    p |= {"gt_empty": d / "gt_empty", "res_empty": d / "res_empty"}

    # configs
    yamls = {
        "y_abc": "high_thresh: abc\n",
        "y_sigma_nan": "spatial:\n  sigma: .nan\n",
        "y_smoothing": "smoothing: 1.5\n",
        "y_list": "- high_thresh\n- 0.5\n",
        "y_broken": "high_thresh: [0.5\n",
        "y_unknown": "high_threshold: 0.5\n",
        "y_pipe_score": "min_score: .nan\ntracker:\n  window: 16\n",
        "y_perturb": "miss_rate: lots\n",
        "y_sim": "sequences: many\n",
        "y_int_keys": "1: 2\n",
        "y_bom": "\ufeffsmoothing: 0.0\n",
        "y_dupkey": "tracker:\n  window: 16\n  window: 20\n",
        "y_exponent": "spatial:\n  sigma: 6e-1\n",
        "y_sim_escape": "name: ../../x\n",
        "y_sim_frames": "scene:\n  frames: [5, 2]\n",
        "y_sim_uavs": "scene:\n  dynamics:\n    n_uav: [0, 0]\n",
        "y_sim_split": "splits:\n  train: -1\n",
        "y_pt_nan": "center_jitter: .nan\n",
        "y_pt_short": "burst_len: [3]\n",
        "y_pt_float": "burst_len: [3.5, 10]\n",
        "y_pt_score": "high_score_range: [0.6, 2.0]\n",
    }
    for key, text in yamls.items():
        (d / f"{key}.yaml").write_text(text)
        p[key] = d / f"{key}.yaml"
    (d / "y_latin.yaml").write_bytes(b"high_thresh: 0.5  # r\xe9glage\n")
    p["y_latin"] = d / "y_latin.yaml"
    (d / "j_latin.json").write_bytes(b'{"tuned": {}, "note": "r\xe9glage"}\n')
    p["j_latin"] = d / "j_latin.json"
    (d / "j_tuned_list.json").write_text('{"tuned": [1, 2]}\n')
    p["j_tuned_list"] = d / "j_tuned_list.json"
    for key, text in {"j_no_tuned": "{}", "j_tuned_empty": '{"tuned": {}}', "j_tuned_other": '{"tuned": {"ocsort": {'
                      '"params": {"det_thresh": 0.3}}}}'}.items():  # fmt: skip
        (d / f"{key}.json").write_text(text + "\n")
        p[key] = d / f"{key}.json"
    return {k: str(v) for k, v in p.items()}


@pytest.fixture(autouse=True)
def _empty_export_cache(tmp_path: Path, monkeypatch) -> None:
    """Each case with an empty onnxruntime export cache, as on a fresh install: a mistake must be refused before
    any model is exported (an export prints a note and takes seconds)."""
    monkeypatch.setenv("SCTMOT_CACHE", str(tmp_path / "cache"))


@pytest.fixture
def outputs(tmp_path: Path) -> dict[str, str]:
    """Output places that already hold files: OUT/ with a result file, a JSON report, a read-only folder."""
    out = tmp_path / "out"
    out.mkdir()
    (out / "SYN-A.txt").write_text("1,1,0,0,1,1,1,-1,-1,-1\n")
    (tmp_path / "prev.json").write_text('{"keep": true}\n')
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o555)
    return {"out": str(out), "json": str(tmp_path / "prev.json"), "ro": str(ro)}


def _snapshot(*roots: str | Path) -> dict[str, bytes]:
    return {str(p): p.read_bytes() for r in roots for p in Path(r).rglob("*") if p.is_file()}


TRACK = "track {seq} --out {out} --predictor cv"
TRACK_DET = "track --seqs {gt} --detections {det} --out {out} --predictor cv"
EVAL = "eval --gt {gt} --results {res}"
FORECAST = "forecast --gt {gt} --predictors cv"
BACKEND = "bench backend --gt {gt} --detections {det} --trackers sctmot+cv"

#: id -> (arguments, text the error line must contain)
CASES: dict[str, tuple[str, str]] = {
    # ---------------------------------------------------------------- simulate
    "simulate out is a file": ("simulate --out {afile} --frames 2 --sequences 1", "afile"),
    "simulate out under a file": ("simulate --out {afile}/sub --frames 2 --sequences 1", "afile"),
    "simulate unknown preset": ("simulate --out {out}/s --preset nope", "nope"),
    "simulate bad size": ("simulate --out {out}/s --size 0x10", "--size"),
    "simulate size not WxH": ("simulate --out {out}/s --size big", "--size"),
    "simulate preset field type": ("simulate --out {out}/s --preset {y_sim}", "sequences"),
    "simulate preset not UTF-8": ("simulate --out {out}/s --preset {y_latin}", "y_latin.yaml"),
    "simulate replay a file": ("simulate --out {out}/s --replay {afile}", "afile: is a file, not a folder of MOT"),
    "eval gt a file": ("eval --gt {afile} --results {res}", "afile: is a file, not a folder of MOT sequences"),
    "eval-appearance data a file": ("eval-appearance --data {afile}", "afile: is a file, not a folder of MOT"),
    "simulate replay with frames": ("simulate --out {out}/s --replay {mini} --frames 2", "--frames would not be used"),
    "simulate replay with a preset": (
        "simulate --out {out}/s --replay {mini} --preset mini --size 64x64",
        "--preset, --size would not be used",
    ),  # fmt: skip
    "simulate replay missing": ("simulate --out {out}/s --replay {out}/nope", "no such directory"),
    "simulate replay huge gt": ("simulate --out {out}/s --replay {gt_huge}", "gt.txt:1"),
    "simulate replay onto its own root": ("simulate --out {mini} --replay {mini}", "written over the replayed"),
    "simulate replay onto its sequence": (
        "simulate --out {mini} --replay {mini}/SynthSwarm-mini-001",
        "written over the replayed",
    ),
    "simulate replay inside its sequence": (
        "simulate --out {mini}/SynthSwarm-mini-001/x --replay {mini}",
        "written over the replayed",
    ),
    "simulate preset name escapes --out": ("simulate --out {out}/s --preset {y_sim_escape}", "name"),
    "simulate preset frames reversed": ("simulate --out {out}/s --preset {y_sim_frames}", "frames"),
    "simulate preset no UAVs": ("simulate --out {out}/s --preset {y_sim_uavs}", "n_uav"),
    "simulate preset negative split": ("simulate --out {out}/s --preset {y_sim_split}", "splits"),
    "simulate negative seed": ("simulate --out {out}/s --seed -1", "--seed"),
    # ---------------------------------------------------------------- perturb
    "perturb preset nan jitter": ("perturb --gt {gt} --out {out} --seed 0 --preset {y_pt_nan}", "center_jitter"),
    "perturb preset one-value range": ("perturb --gt {gt} --out {out} --seed 0 --preset {y_pt_short}", "burst_len"),
    "perturb preset float frames": ("perturb --gt {gt} --out {out} --seed 0 --preset {y_pt_float}", "burst_len[0]"),
    "perturb preset score above 1": ("perturb --gt {gt} --out {out} --seed 0 --preset {y_pt_score}", "high_score"),
    "perturb out is a file": ("perturb --gt {gt} --out {afile} --seed 0", "afile"),
    "perturb out under a file": ("perturb --gt {gt} --out {afile}/sub --seed 0", "afile"),
    "perturb gt missing": ("perturb --gt {out}/nope --out {out} --seed 0", "no such directory"),
    "perturb unknown preset": ("perturb --gt {gt} --out {out} --seed 0 --preset nope", "nope"),
    "perturb preset field type": ("perturb --gt {gt} --out {out} --seed 0 --preset {y_perturb}", "miss_rate"),
    "perturb negative seed": ("perturb --gt {gt} --out {out} --seed -1", "--seed"),
    "perturb huge gt": ("perturb --gt {gt_huge} --out {out} --seed 0", "gt.txt:1"),
    "perturb seqinfo not UTF-8": ("perturb --gt {gt_latin_ini} --out {out} --seed 0", "seqinfo.ini"),
    "perturb gt not UTF-8": ("perturb --gt {gt_latin_gt} --out {out} --seed 0", "gt.txt"),
    # ---------------------------------------------------------------- detect
    "detect out under a file": ("detect --seqs {mini} --out {afile}/sub", "afile"),
    "detect min-score nan": ("detect --seqs {mini} --out {out} --min-score nan", "--min-score"),
    "detect min-score 2": ("detect --seqs {mini} --out {out} --min-score 2", "--min-score"),
    "detect batch 0": ("detect --seqs {mini} --out {out} --batch 0", "--batch"),
    "detect input not /32": ("detect --seqs {mini} --out {out} --input 100x100", "--input"),
    "detect missing weights": ("detect --seqs {mini} --out {out} --weights {out}/nope.safetensors", "nope"),
    "detect gt-only": ("detect --seqs {gt} --out {out}", "image folder"),
    "detect weights of NaN": ("detect --seqs {mini} --out {out} --weights {w_nan}", "weights hold NaN or inf"),
    "eval-detector weights of NaN": ("eval-detector --data {mini} --weights {w_nan}", "weights hold NaN or inf"),
    # ---------------------------------------------------------------- track
    "track out under a file": ("track --seqs {gt} --detections {det} --out {afile}/sub --predictor cv", "afile"),
    "track config value type": (TRACK_DET + " --config {y_abc}", "high_thresh"),
    "track detector empty": ("track {mini} --out {out} --predictor cv --detector=", "detector = '' must be a weights"),
    "track appearance empty": ("track {mini} --out {out} --predictor cv --appearance=", "must be a weights file"),
    "track config empty": (TRACK + " --config=", "config: an empty name"),
    "track camera index huge": ("track 99999999999999999999 --out {out}", "camera 99999999999999999999: a camera"),
    "export weights empty": ("export onnx --weights= --out {out}/x.onnx", "weights: an empty name"),
    "export out where no file goes": ("export onnx --weights smtp --out /proc/sctmot-x.onnx", "takes no files"),
    "eval json where no file goes": ("eval --gt {gt} --results {res} --json /proc/sctmot-x.json", "takes no files"),
    "track config sigma nan": (TRACK_DET + " --config {y_sigma_nan}", "spatial.sigma"),
    "track config smoothing": (TRACK_DET + " --config {y_smoothing}", "smoothing"),
    "track config not UTF-8": (TRACK_DET + " --config {y_latin}", "y_latin.yaml"),
    "track config not a mapping": (TRACK_DET + " --config {y_list}", "y_list.yaml"),
    "track out is the detections": ("track --seqs {gt} --detections {det} --out {det} --predictor cv", "inputs"),
    "track threads huge": (TRACK_DET + " --threads 100000000000000000000", "--threads"),
    "track detections with a fusion": (TRACK_DET + " --fusion tgstff", "--fusion would not be used"),
    "track detections with a video": (TRACK_DET + " --save-video", "--save-video would not be used"),
    "track appearance of another kind": (
        "track {mini} --out {out} --predictor cv --appearance detector-nano-synthswarm",
        "expected appearance",
    ),  # fmt: skip
    "track seqinfo of another size": ("track {mini_size} --out {out} --predictor cv --no-appearance", "640x"),
    "detect detector and weights": (
        "detect --seqs {mini} --out {out} --detector x.onnx --weights detector-nano-synthswarm",
        "give one of them",
    ),  # fmt: skip
    "bench paper fusion of another kind": (
        "bench paper --data {mini} --out {out} --fusion x=smtp",
        "expected detector",
    ),
    "bench paper quick with a missing root": ("bench paper --quick --data {out}/nope --out {out}", "no such folder"),
    "bench appearance negative uavs": ("bench appearance --data {mini} --uavs -5 --json {json}", "--uavs"),
    "bench detector no preset": ("bench detector --preset , --iters 1 --json {json}", "--preset"),
    "track config key twice": (TRACK_DET + " --config {y_dupkey}", "y_dupkey.yaml:3"),
    "track set sigma inf": (TRACK_DET + " --set spatial.sigma=.inf", "spatial.sigma"),
    "track set window huge": (TRACK_DET + " --set window=100000000", "window"),
    "track set cmc quality 0": (TRACK_DET + " --set cmc.quality=0", "quality"),
    "track set cmc downscale inf": (TRACK_DET + " --set cmc.downscale=.inf", "downscale"),
    "track set cmc corners -1": (TRACK_DET + " --set cmc.max_corners=-1", "max_corners"),
    "track set cmc ransac nan": (TRACK_DET + " --set cmc.ransac_px=.nan", "ransac_px"),
    "track config bad YAML": (TRACK_DET + " --config {y_broken}", "y_broken.yaml"),
    "track config unknown field": (TRACK_DET + " --config {y_unknown}", "high_threshold"),
    "track config min_score nan": (TRACK_DET + " --config {y_pipe_score}", "min_score"),
    "track config keys not names": (TRACK_DET + " --config {y_int_keys}", "y_int_keys.yaml:1"),
    "track config missing": (TRACK_DET + " --config {out}/nope.yaml", "no such config file"),
    "track set sigma nan": (TRACK_DET + " --set spatial.sigma=nan", "spatial.sigma"),
    "track set sigma negative": (TRACK_DET + " --set spatial.sigma=-1", "spatial.sigma"),
    "track set smoothing nan": (TRACK_DET + " --set smoothing=.nan", "smoothing"),
    "track set window 1": (TRACK_DET + " --set window=1", "window"),
    "track set thresholds crossed": (TRACK_DET + " --set low_thresh=0.9", "low_thresh"),
    "track set min_score 2": (TRACK_DET + " --set min_score=2", "min_score"),
    "track set threads -1": (TRACK_DET + " --set threads=-1", "threads"),
    "track set cmc method": (TRACK_DET + " --set cmc.method=optical", "cmc method must be one of"),
    "track min-score nan": (TRACK_DET + " --min-score nan", "--min-score"),
    "track min-score 2": (TRACK_DET + " --min-score 2", "--min-score"),
    "track huge detection": ("track --seqs {gt} --detections {det_huge} --out {out} --predictor cv", "SYN-A.txt:61"),
    "track nan detection": ("track --seqs {gt} --detections {det_nan} --out {out} --predictor cv", "SYN-A.txt:61"),
    "track zero-width detection": ("track --seqs {gt} --detections {det_zerow} --out {out} --predictor cv", ":61"),
    "track score above 1": ("track --seqs {gt} --detections {det_score2} --out {out} --predictor cv", ":61"),
    "track predictor weights mismatch": (
        "track --seqs {gt} --detections {det} --out {out} --predictor eqmotion --weights {smtp}",
        "eqmotion",
    ),
    "track seqinfo not UTF-8": ("track --seqs {gt_latin_ini} --detections public --out {out}", "seqinfo.ini"),
    "track source missing": ("track {out}/nope.mp4 --out {out}", "no such video file or image folder"),
    # ---------------------------------------------------------------- demo
    "demo out under a file": ("demo --out {afile}/sub --frames 2", "afile"),
    "demo replay missing": ("demo --out {out} --replay {out}/nope", "nope"),
    "demo replay huge gt": ("demo --out {out} --replay {gt_huge}", "gt.txt:1"),
    "demo replay with frames": ("demo --out {out} --replay {gt_huge} --frames 2", "--frames would not be used"),
    "demo frames 1": ("demo --out {out} --frames 1", "--frames"),
    # ---------------------------------------------------------------- eval
    "eval no result names a gt sequence": ("eval --gt {gt} --results {mini}", "no result file names a gt sequence"),
    "eval json onto a results file": (EVAL + " --json {res}/SYN-A.txt", "is no JSON report"),
    "bench backend json onto a detection file": (BACKEND + " --json {det}/SYN-A.txt", "is no JSON report"),
    "eval-appearance json onto the gt": ("eval-appearance --data {mini} --json {seq}/gt/gt.txt", "is no JSON report"),
    "export out not .onnx": ("export onnx --weights smtp --out {out}/smtp.safetensors", "*.onnx"),
    "export input huge": ("export onnx --out {out}/d.onnx --input 99999999999999999968x32", "--input"),
    "bench simulator size huge": ("bench simulator --size 100000x100000 --json {json}", "--size"),
    "bench simulator uavs huge": ("bench simulator --uavs 100000000 --json {json}", "--uavs"),
    "eval json is a folder": (EVAL + " --json {out}", "--json"),
    "eval json under a file": (EVAL + " --json {afile}/s.json", "--json"),
    "eval switches is a folder": (EVAL + " --switches {out}", "--switches"),
    "eval switches under a file": (EVAL + " --switches {afile}/s.csv", "--switches"),
    "eval gt missing": ("eval --gt {out}/nope --results {res} --json {json}", "no such directory"),
    "eval huge result box": ("eval --gt {gt} --results {res_huge} --json {json}", "SYN-A.txt:61"),
    "eval duplicate result id": ("eval --gt {gt} --results {res_dup} --json {json}", "duplicate id"),
    "eval huge gt box": ("eval --gt {gt_huge} --results {res} --json {json}", "gt.txt:1"),
    "eval gt not UTF-8": ("eval --gt {gt_latin_gt} --results {res} --json {json}", "gt.txt"),
    "eval seqinfo not UTF-8": ("eval --gt {gt_latin_ini} --results {res} --json {json}", "seqinfo.ini"),
    "eval results folder missing": ("eval --gt {gt} --results {out}/nope --json {json}", "no such results directory"),
    "eval seqinfo zero width": ("eval --gt {gt_zero_w} --results {res} --json {json}", "imWidth must be > 0"),
    "eval seqinfo not an ini file": ("eval --gt {gt_not_ini} --results {res} --json {json}", "seqinfo.ini"),
    "eval seqLength huge": ("eval --gt {gt_huge_len} --results {res}", "seqLength=99999999999999 is above"),
    "track seqLength huge": (
        "track --seqs {gt_huge_len} --detections {det} --out {out} --predictor cv",
        "seqLength=99999999999999 is above",
    ),
    "eval split selects nothing": ("eval --gt {gt} --results {res} --split uavswarm-val", "selects no sequence"),
    # ---------------------------------------------------------------- eval-detector
    "eval-detector a root twice": (
        "eval-detector --data {mini},{mini} --weights detector-nano-synthswarm --json {json}",
        "given twice",
    ),  # fmt: skip
    "eval-detector json is a folder": (
        "eval-detector --data {mini} --weights detector-nano-synthswarm --json {out}",
        "--json",
    ),  # fmt: skip
    "eval-detector low-thresh nan": (
        "eval-detector --data {mini} --weights detector-nano-synthswarm --low-thresh nan --json {json}",
        "--low-thresh",
    ),  # fmt: skip
    "eval-detector high-thresh 2": (
        "eval-detector --data {mini} --weights detector-nano-synthswarm --high-thresh 2 --json {json}",
        "--high-thresh",
    ),  # fmt: skip
    "eval-detector thresholds crossed": (
        "eval-detector --data {mini} --weights detector-nano-synthswarm "
        "--low-thresh 0.6 --high-thresh 0.5 --json {json}",
        "--low-thresh",
    ),  # fmt: skip
    "eval-detector gt-only": (
        "eval-detector --data {gt} --weights detector-nano-synthswarm --json {json}",
        "frames",
    ),  # fmt: skip
    "eval-detector missing weights": (
        "eval-detector --data {mini} --weights {out}/nope.safetensors --json {json}",
        "nope",
    ),  # fmt: skip
    # ---------------------------------------------------------------- eval-appearance
    "eval-appearance json is a folder": ("eval-appearance --data {mini} --clips 1 --json {out}", "--json"),
    "eval-appearance missing weights": (
        "eval-appearance --data {mini} --weights {out}/nope.safetensors --json {json}",
        "nope",
    ),  # fmt: skip
    "eval-appearance clip of one frame": ("eval-appearance --data {mini} --clip 1 --json {json}", "--clip"),
    "eval-appearance gt-only": ("eval-appearance --data {gt} --json {json}", "crops"),
    # ---------------------------------------------------------------- forecast
    "forecast weights of another kind": (
        "forecast --gt {gt} --predictors eqmotion --weights eqmotion={smtp} --json {json}",
        "eqmotion",
    ),
    "forecast history longer than every track": (FORECAST + " --history 1000 --json {json}", "--history"),
    "forecast json is a folder": (FORECAST + " --json {out}", "--json"),
    "forecast plot under a file": (FORECAST + " --plot {afile}/p.png", "--plot"),
    "forecast plot is a folder": (FORECAST + " --plot {out}", "--plot"),
    "forecast plot not an image": (FORECAST + " --plot {out}/p.txt", "--plot"),
    "forecast no predictor": ("forecast --gt {gt} --predictors ,", "--predictors"),
    "forecast plot onto a frame": (
        "forecast --gt {mini} --predictors cv --history 2 --horizon 1 "
        "--plot {mini}/SynthSwarm-mini-001/img1/000001.jpg",
        "inside the input sequence",
    ),
    "eval json onto a seqinfo": (EVAL + " --json {gt}/SYN-A/seqinfo.ini", "no JSON report"),
    "eval json inside a sequence": (EVAL + " --json {gt}/SYN-A/x.json", "inside the input sequence"),
    "eval switches onto a seqinfo": (EVAL + " --switches {gt}/SYN-A/seqinfo.ini", "inside the input sequence"),
    "eval json and switches one file": (EVAL + " --json {out}/r.json --switches {out}/r.json", "both"),
    "bench backend json onto its config": (BACKEND + " --config {j_no_tuned} --json {j_no_tuned}", "inputs"),
    "perturb out inside a sequence": ("perturb --gt {gt} --out {gt}/SYN-A/gt --seed 0", "inside the input sequence"),
    "detect out inside a sequence": (
        "detect --seqs {mini} --out {mini}/SynthSwarm-mini-001/img1",
        "inside the input sequence",
    ),  # fmt: skip
    "forecast predictor twice": ("forecast --gt {gt} --predictors cv,cv", "named twice"),
    "bench backend tracker twice": (
        "bench backend --gt {gt} --detections {det} --trackers sctmot+cv,bytetrack,sctmot+cv",
        "'sctmot+cv' is named twice",
    ),
    "bench backend unknown predictor": (
        "bench backend --gt {gt} --detections {det} --trackers sctmot+nope",
        "unknown motion predictor 'nope'",
    ),
    "forecast plot frame beyond the sequence": (
        "forecast --gt {gt} --predictors cv --plot {out}/p.png --plot-frame 1000000000000000",
        "SYN-A has 30 frames",
    ),
    "forecast plot frame 0": ("forecast --gt {gt} --predictors cv --plot {out}/p.png --plot-frame 0", "--plot-frame"),
    "bench backend preset twice": (BACKEND + " --tune-on {gt} --tune-presets easy,easy", "'easy' is named twice"),
    "bench detector preset twice": ("bench detector --preset nano,nano --iters 1", "'nano' is named twice"),
    "track --split of an image folder": (
        "track {mini}/SynthSwarm-mini-001/img1 --out {out} --split uavswarm-val",
        "--split uavswarm-val",
    ),
    "track empty --out": ("track {seq} --out= --predictor cv", "--out': an empty path"),
    "eval empty --gt": ("eval --gt= --results {res}", "--gt': an empty path"),
    "forecast plot-seq without plot": (FORECAST + " --plot-seq SYN-A", "--plot"),
    "forecast horizon 0": (FORECAST + " --horizon 0 --json {json}", "--horizon"),
    "forecast unknown predictor": ("forecast --gt {gt} --predictors nope --json {json}", "nope"),
    "forecast huge gt": ("forecast --gt {gt_huge} --predictors cv --json {json}", "gt.txt:1"),
    "forecast unknown plot-seq": (FORECAST + " --plot {out}/p.png --plot-seq NOPE --json {json}", "NOPE"),
    # ---------------------------------------------------------------- bench simulator
    "bench simulator json is a folder": ("bench simulator --frames 1 --sequences 1 --json {out}", "--json"),
    "bench simulator json under a file": (
        "bench simulator --frames 1 --sequences 1 --json {afile}/b.json",
        "--json",
    ),  # fmt: skip
    "bench simulator bad size": ("bench simulator --frames 1 --sequences 1 --size 0x0 --json {json}", "--size"),
    "bench simulator uavs 0": ("bench simulator --frames 1 --sequences 1 --uavs 0 --json {json}", "--uavs"),
    "bench simulator unknown preset": ("bench simulator --preset nope --frames 1 --json {json}", "nope"),
    # ---------------------------------------------------------------- bench detector
    "bench detector device tpu": ("bench detector --iters 1 --device tpu --json {json}", "--device"),
    "bench detector json is a folder": ("bench detector --iters 1 --json {out}", "--json"),
    "bench detector unknown preset": ("bench detector --iters 1 --preset huge --json {json}", "huge"),
    "bench detector missing weights": (
        "bench detector --iters 1 --weights {out}/nope.safetensors --json {json}",
        "nope",
    ),  # fmt: skip
    # ---------------------------------------------------------------- bench backend
    "bench backend json is a folder": (BACKEND + " --json {out}", "--json"),
    "bench backend config value type": (BACKEND + " --config {y_abc} --json {json}", "high_thresh"),
    "bench backend set sigma nan": (BACKEND + " --set spatial.sigma=nan --json {json}", "spatial.sigma"),
    "bench backend huge detection": (
        "bench backend --gt {gt} --detections {det_huge} --trackers sctmot+cv --json {json}",
        "SYN-A.txt:61",
    ),
    "bench backend weights mismatch": (BACKEND + " --weights eqmotion={smtp} --json {json}", "eqmotion"),
    "bench backend params-from missing": (BACKEND + " --params-from {out}/nope.json --json {json}", "nope.json"),
    "bench backend params-from not UTF-8": (BACKEND + " --params-from {j_latin} --json {json}", "j_latin.json"),
    "bench backend params-from tuned list": (BACKEND + " --params-from {j_tuned_list} --json {json}", "'tuned'"),
    "bench backend params-from without tuned": (BACKEND + " --params-from {j_no_tuned}", "no 'tuned' table"),
    "bench backend params-from tuned empty": (BACKEND + " --params-from {j_tuned_empty}", "'tuned' table is empty"),
    "bench backend params-from other trackers": (BACKEND + " --params-from {j_tuned_other}", "settings of ocsort"),
    "bench backend tune-seqs 0": (BACKEND + " --tune-on {gt} --tune-seqs 0 --json {json}", "--tune-seqs"),
    # ---------------------------------------------------------------- bench pipeline
    "bench pipeline out is a file": ("bench pipeline --data {mini} --out {afile} --trackers sctmot", "afile"),
    "bench pipeline json is a folder": (
        "bench pipeline --data {mini} --out {out} --trackers sctmot --json {out}",
        "--json",
    ),  # fmt: skip
    "bench pipeline out inside the data": ("bench pipeline --data {mini} --out {mini}/run --trackers sctmot", "inside"),
    "bench pipeline images and gt-only": (
        "bench pipeline --data {mix} --out {out} --trackers sctmot",
        "{mix}/SYN-A: no frames in img1/",
    ),  # fmt: skip
    "bench paper images and gt-only": ("bench paper --data {mix} --out {out}", "{mix}/SYN-A: no frames in img1/"),
    "bench paper every gt empty": ("bench paper --data {mini_egt} --out {out}", "every gt.txt is empty"),
    "bench pipeline gt-only": ("bench pipeline --data {gt} --out {out} --trackers sctmot --json {json}", "image"),
    # ---------------------------------------------------------------- bench appearance
    "bench appearance json is a folder": (
        "bench appearance --data {mini} --frames 1 --repeats 3 --json {out}",
        "--json",
    ),  # fmt: skip
    "bench appearance uavs not numbers": ("bench appearance --data {mini} --uavs a,b --json {json}", "--uavs"),
    "bench appearance gt-only": ("bench appearance --data {gt} --frames 1 --json {json}", "image"),
    # ---------------------------------------------------------------- counts a typo makes huge (ran until killed)
    "eval-appearance clips huge": ("eval-appearance --data {mini} --clips 1000000000000000", "--clips"),
    "eval-appearance max-ids huge": ("eval-appearance --data {mini} --max-ids 1000000000000000", "--max-ids"),
    "bench appearance repeats huge": ("bench appearance --data {mini} --repeats 1000000000000000", "--repeats"),
    "bench detector iters huge": ("bench detector --iters 1000000000000000", "--iters"),
    "bench detector matmul huge": ("bench detector --iters 1 --matmul-size 100000", "--matmul-size"),
}

if not importlib.util.find_spec("torch") or not __import__("torch").cuda.is_available():
    CASES["bench detector cuda without a GPU"] = ("bench detector --iters 1 --device cuda --json {json}", "--device")

#: Cases that need a writable-permission check, which root bypasses.
PERMISSION_CASES: dict[str, tuple[str, str]] = {
    "track out not writable": (TRACK_DET.replace("{out}", "{ro}/sub"), "{ro}"),
    "eval json not writable": (EVAL + " --json {ro}/s.json", "--json"),
    "perturb out not writable": ("perturb --gt {gt} --out {ro} --seed 0", "not writable"),
}


def _check_one_error(args: str, expect: str, places: dict[str, str], capsys) -> None:
    roots = Path(places["json"]).parent, Path(places["gt"]).parent  # the test's outputs, every input
    before = _snapshot(*roots)
    code, err = _run(args.format(**places).split(), capsys)
    lines = [line for line in err.splitlines() if line.strip()]
    assert "Traceback" not in err, err
    assert code == 2 and len(lines) == 1 and lines[0].startswith("error: "), err
    assert expect.format(**places) in lines[0], err
    after = _snapshot(*roots)
    assert {k: after.get(k) for k in before} == before, "a file that existed before the run was changed"


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_one_error_line_before_any_work(case, inputs, outputs, capsys):
    args, expect = CASES[case]
    _check_one_error(args, expect, inputs | outputs, capsys)


@pytest.mark.parametrize("case", list(PERMISSION_CASES))
def test_unwritable_output_is_one_error_line(case, inputs, outputs, capsys, monkeypatch):
    """OUT/ro is mode 0555; root, whom permission bits do not stop, is told so by a stand-in ``os.access``."""
    if ROOT_USER:
        real, ro = os.access, outputs["ro"]
        denied = lambda p, mode: bool(mode & os.W_OK) and str(p).startswith(ro)  # noqa: E731
        monkeypatch.setattr(os, "access", lambda p, mode, **kw: not denied(p, mode) and real(p, mode, **kw))
    args, expect = PERMISSION_CASES[case]
    _check_one_error(args, expect, inputs | outputs, capsys)


# ---------------------------------------------------------------------------------------------- accepted edge inputs
def _ok(args: str, places: dict[str, str], capsys) -> tuple[str, str]:
    from sctmot.cli import main

    try:
        main(args.format(**places).split())
    except SystemExit as exc:
        assert exc.code in (0, None), capsys.readouterr().err
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "error:" not in err, err
    return out, err


def test_byte_order_marks_are_accepted(inputs, outputs, capsys):
    """seqinfo.ini, gt.txt and a YAML config saved with a UTF-8 byte-order mark (Windows editors) read as usual."""
    out, _ = _ok("eval --gt {gt_bom} --results {res}", inputs | outputs, capsys)
    assert "SYN-A     100.00" in out
    out, _ = _ok("forecast --gt {gt_bom} --predictors cv", inputs | outputs, capsys)
    assert "windows" in out
    _ok(
        "track --seqs {gt} --detections {det} --predictor cv --config {y_bom} --out {out}/bom", inputs | outputs, capsys
    )
    assert (Path(outputs["out"]) / "bom" / "SYN-A.txt").is_file()


def test_crlf_detection_files_are_accepted(inputs, outputs, tmp_path, capsys):
    det = tmp_path / "det_crlf"
    det.mkdir()
    for f in Path(inputs["det"]).iterdir():
        (det / f.name).write_bytes(f.read_bytes().replace(b"\n", b"\r\n"))
    _ok(f"track --seqs {{gt}} --detections {det} --predictor cv --out {{out}}/crlf", inputs | outputs, capsys)
    assert (Path(outputs["out"]) / "crlf" / "SYN-B.txt").read_text().count("\n") > 0


def test_a_sequence_without_gt_keeps_the_combined_row_count_weighted(inputs, outputs, capsys):
    """MOTA of a sequence with no gt box is undefined (``-``, ``null``); COMBINED is 1 - (FN + FP + IDSW) / GT over
    the summed counts, so the 30 false positives on it halve SYN-A's 60 boxes' MOTA of 100 %, instead of the
    -6000 % a sequence set without gt scored."""
    places = inputs | outputs
    out, _ = _ok("eval --gt {gt_empty} --results {res_empty} --json {json}", places, capsys)
    doc = json.loads(Path(places["json"]).read_text())
    assert doc["sequences"]["EMPTY"]["MOTA"] is None and doc["sequences"]["EMPTY"]["FP"] == 30
    assert doc["sequences"]["SYN-A"]["MOTA"] == 100.0
    assert doc["combined"]["MOTA"] == pytest.approx(100 * (1 - 30 / 60)) and doc["combined"]["FP"] == 30
    assert out.splitlines()[1].split()[:5] == ["EMPTY", "0.00", "0.00", "0.00", "-"]
    _ok("eval --gt {gt_empty}/EMPTY --results {res_empty} --json {json}", places, capsys)
    doc = json.loads(Path(places["json"]).read_text())
    assert doc["combined"]["MOTA"] is None and doc["combined"]["FP"] == 30


def test_a_truncated_jpeg_is_skipped_with_one_warning(inputs, outputs, tmp_path, capsys):
    import shutil

    data = tmp_path / "mini"
    shutil.copytree(inputs["mini"], data)
    frame = next(data.glob("*/img1/000002.jpg"))
    frame.write_bytes(frame.read_bytes()[: frame.stat().st_size // 2])
    with pytest.warns(CorruptFrameWarning) as caught:  # the CLI prints each as one "warning:" line
        out, _ = _ok(f"track {data} --out {{out}}/jpeg --predictor cv --no-appearance", inputs | outputs, capsys)
    assert [str(w.message) for w in caught] == [f"{frame}: truncated JPEG (no end-of-image marker; OpenCV would "
                                                "fill the rest grey); frame 2 skipped"]  # fmt: skip
    assert "1 corrupt frame(s) skipped" in out
    assert 2 not in read_results(Path(outputs["out"]) / "jpeg" / f"{frame.parents[1].name}.txt").frames()


def test_a_float_in_exponent_notation_is_read_as_a_number(inputs, outputs, capsys):
    """YAML 1.1 (PyYAML) reads ``6e-1`` as text; a float field takes it as the number it spells."""
    _ok(TRACK_DET + " --config {y_exponent}", inputs | outputs, capsys)
    _ok(TRACK_DET + " --set spatial.sigma=6e-1", inputs | outputs, capsys)


@pytest.mark.parametrize(
    ("args", "folder", "flag"),
    [
        (
            "track {mini} --out {out} --save-video --predictor cv --no-appearance",
            "SynthSwarm-mini-001.mp4",
            "--save-video",
        ),
        ("track {mini} --out {out} --predictor cv --no-appearance", "SynthSwarm-mini-001.txt", "--out"),
        ("simulate --out {out}/sim --frames 2 --sequences 1 --preview", "sim/preview.png", "--preview"),
        ("demo --out {out} --frames 2", "sheet.png", "--out"),
    ],
)
def test_an_output_file_that_is_a_folder_is_an_error_before_the_frames(args, folder, flag, inputs, outputs, capsys):
    (Path(outputs["out"]) / folder).mkdir(parents=True)
    _check_one_error(args, f"{flag} {{out}}/{folder}: is a folder", inputs | outputs, capsys)


def test_frames_of_a_few_pixels_and_a_folder_named_like_an_image_are_accepted(tmp_path, outputs, capsys):
    import cv2
    import numpy as np

    for size in [(1, 1), (2, 2), (1, 300), (300, 1)]:
        folder = tmp_path / f"im_{size[0]}x{size[1]}"
        folder.mkdir()
        for i in range(3):
            cv2.imwrite(str(folder / f"{i:03d}.png"), np.full((*size, 3), 90 + i, np.uint8))
        (folder / "004.jpg").mkdir()  # a folder, not an image: not a frame
        _ok(f"track {folder} --out {{out}} --predictor cv --no-appearance --backend torch", outputs, capsys)
        assert len(read_results(Path(outputs["out"]) / f"{folder.name}.txt")) == 0


def test_a_gt_only_or_empty_gt_sequence_is_skipped_with_one_warning_line(inputs, tmp_path, capsys):
    """eval-appearance dropped a gt-only sequence without a word and refused the run for one with an empty gt."""
    import shutil

    root = tmp_path / "mixed"
    shutil.copytree(inputs["mix"], root)
    shutil.copytree(Path(inputs["mini_egt"]) / "SynthSwarm-mini-001", root / "EMPTY")
    with pytest.warns(UserWarning) as caught:  # the CLI prints each as one "warning:" line
        out, _ = _ok(f"eval-appearance --data {root} --clips 2 --clip 2", {}, capsys)
    assert [str(w.message) for w in caught] == ["SYN-A: no frames in img1/ (gt only), skipped",
                                                "EMPTY: no visible ground-truth box with an image to crop, "
                                                "skipped"]  # fmt: skip
    assert "chance" in out


def test_a_clip_longer_than_every_sequence_is_a_warning(inputs, capsys):
    """eval-appearance --clip 1000 on short sequences scored shorter clips without a word (audit 4, S9)."""
    with pytest.warns(UserWarning, match="clips of 1000 frames are longer than every sequence") as caught:
        out, _ = _ok("eval-appearance --data {mini} --clips 2 --clip 1000", inputs, capsys)
    assert len(caught) == 1 and "chance" in out


def test_a_lower_case_sequence_section_is_accepted(inputs, outputs, capsys):
    out, _ = _ok("eval --gt {gt_lower} --results {res}", inputs | outputs, capsys)
    assert "SYN-A" in out


def test_an_image_extension_without_its_dot_is_accepted(inputs, outputs, capsys):
    _ok("track {mini_ext} --out {out} --predictor cv --no-appearance --backend torch", inputs | outputs, capsys)
    assert (Path(outputs["out"]) / "E.txt").is_file()


def test_opencv_and_ffmpeg_print_nothing_beside_the_error_line(tmp_path):
    """Their own log lines ("moov atom not found") go to the process's stderr, below Python: a real process."""
    import subprocess
    import sys

    video = tmp_path / "notes.mp4"
    video.write_text("not a video\n")
    env = {k: v for k, v in os.environ.items() if not k.startswith("OPENCV_")}
    cmd = [sys.executable, "-m", "sctmot", "track", str(video), "--out", str(tmp_path / "o"), "--predictor", "cv"]
    run = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=120)
    assert run.returncode == 2 and run.stderr.strip().splitlines() == [
        f"error: {video}: cannot open video (corrupt or unsupported format)"
    ], run.stderr


def test_an_error_inside_a_progress_bar_is_a_line_of_its_own(tmp_path, capsys):
    """The bar is closed first: the error is not the tail of the bar's line."""
    import shutil

    from sctmot.sim import simulate_dataset
    from test_pipeline_bad_input import _run

    seq = simulate_dataset(tmp_path / "d", preset="mini", seed=1, sequences=1, frames=6)[0]
    (seq / "gt" / "gt.txt").write_text("{\n")  # read once the crop bar has started
    code, err = _run(["eval-appearance", "--data", str(tmp_path / "d"), "--clips", "2", "--clip", "4"], capsys)
    shutil.rmtree(tmp_path / "d")
    assert code == 2 and err.splitlines()[-1].startswith("error: ") and "gt.txt:1" in err.splitlines()[-1], err


def test_a_warning_inside_a_progress_bar_is_a_line_of_its_own():
    """train fusion's "unreadable fusion cache file" warning came out at the tail of its caching bar."""
    import io
    import re

    from tqdm import tqdm

    from sctmot.cli import _one_line_warning

    err = io.StringIO()
    with tqdm(total=2, file=err, desc="cache train") as bar:
        bar.update(1)
        err.write(_one_line_warning(UserWarning("careful"), UserWarning, "x.py", 1))
        bar.update(1)
    assert "warning: careful" in re.split(r"[\r\n]", err.getvalue()), err.getvalue()


def test_ctrl_c_is_interrupted_exit_130_and_the_bare_command_prints_the_overview(inputs, capsys, monkeypatch):
    """click turns a KeyboardInterrupt into Abort before our handler sees it: it printed "aborted"."""

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr("sctmot.eval.mot_metrics.evaluate_tables", interrupt)
    code, err = _run(EVAL.format(**inputs).split(), capsys)
    assert code == 130 and err.strip().splitlines()[-1] == "interrupted" and "Traceback" not in err, err
    from sctmot.cli import main

    main([])  # returns: exit status 0
    captured = capsys.readouterr()
    assert captured.out.startswith("Usage: sctmot") and not captured.err


@pytest.mark.parametrize(
    ("allocate", "expect"),
    [
        ("torch", "error: out of memory (1.0 EiB asked for at once)"),  # torch's CPU allocator
        ("numpy", "error: out of memory (1.00 EiB asked for at once)"),  # NumPy's MemoryError
        ("overflow", "error: out of memory; "),  # a size beyond any memory
    ],
)
def test_memory_running_out_is_one_error_line(allocate, expect, inputs, capsys, monkeypatch):
    """``--input 16384x16384`` on a small machine raised torch's "DefaultCPUAllocator: can't allocate memory" with a
    traceback; it is one line, exit 1. Another error of the same type keeps its traceback."""
    import numpy as np
    import torch

    huge = {
        "torch": lambda: torch.empty(2**60, dtype=torch.uint8),
        "numpy": lambda: np.empty(2**60, np.uint8),
        "overflow": lambda: torch.empty(2**40, 2**40),
    }[allocate]
    monkeypatch.setattr("sctmot.eval.mot_metrics.evaluate_tables", lambda *args, **kwargs: huge())
    code, err = _run(EVAL.format(**inputs).split(), capsys)
    errors = [line for line in err.splitlines() if "error" in line]  # the eval bar, closed, above it
    assert code == 1 and len(errors) == 1 and err.splitlines()[-1].startswith(expect) and "Traceback" not in err, err


def test_an_os_error_inside_a_progress_bar_is_a_line_of_its_own(inputs, capsys, monkeypatch):
    """train fusion --cache-dir FILE printed "error: FILE File exists" at the tail of its caching bar."""
    import errno

    from tqdm import tqdm

    bars = []

    def fails(*args, **kwargs):
        bars.append(tqdm(total=2, desc="cache train"))  # left open, as a bar over a loop that raises is
        bars[0].update(1)
        raise FileExistsError(errno.EEXIST, "File exists", "/x/cache")

    monkeypatch.setattr("sctmot.eval.mot_metrics.evaluate_tables", fails)
    code, err = _run(EVAL.format(**inputs).split(), capsys)
    assert code == 2 and err.split("\n")[-1] == "error: /x/cache File exists", err
    assert bars[0].disable  # closed by the error handler (tqdm disables a bar it closes), before the error line


def test_a_runtime_error_that_is_not_memory_is_not_hidden(inputs, monkeypatch):
    from sctmot.cli import main

    def broken(*args, **kwargs):
        raise RuntimeError("a bug")

    monkeypatch.setattr("sctmot.eval.mot_metrics.evaluate_tables", broken)
    with pytest.raises(RuntimeError, match="a bug"):
        main(EVAL.format(**inputs).split())
