"""``sctmot bench paper``: every table it promises is produced (the CI-sized ``--quick`` run), bad input is one line."""

from __future__ import annotations

import json

import pytest

from sctmot.cli import main


def test_quick_run_writes_every_table(tmp_path, capsys):
    out = tmp_path / "paper"
    main(["bench", "paper", "--quick", "--out", str(out)])
    doc = json.loads((out / "paper.json").read_text())
    tables = doc["tables"]
    assert {"Table 7: trackers on one detector", "Table 4: motion model in the tracker",
            "Table 3: window T in the tracker"} <= set(tables)  # fmt: skip
    assert [r["row"] for r in tables["Table 7: trackers on one detector"]] == ["sctmot", "bytetrack"]
    assert [r["row"] for r in tables["Table 3: window T in the tracker"]] == ["T = 8 (smtp)", "T = 16 (smtp-T16)"]
    fusion = [n for n in tables if n.startswith("Tables 5-6")]
    assert len(fusion) == 2  # both bases: the bundled detector, then its bundled stage-3 control and fusions
    assert all([r["row"] for r in tables[n]] == ["none", "identity", "ima", "tgstff"] for n in fusion)
    assert all(0 <= r["HOTA"] <= 100 for rows in tables.values() for r in rows)
    md = (out / "paper.md").read_text()
    assert md.count("## Table") == 5 and "| row | HOTA |" in md
    assert (out / "paper.png").stat().st_size > 1000
    assert "wrote" in capsys.readouterr().out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ([], "needs --data"),
        (["--data", "nope"], "no such folder"),
        (["--quick", "--fusion", "tgstff"], "expected NAME=WEIGHTS"),
        (["--quick", "--fusion", "t=missing.safetensors"], "missing.safetensors"),
    ],
)
def test_bad_input_is_one_error(tmp_path, capsys, args, message):
    with pytest.raises(SystemExit) as e:
        main(["bench", "paper", "--out", str(tmp_path / "o"), *args])
    err = capsys.readouterr().err
    assert e.value.code == 2 and message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
