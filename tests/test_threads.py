"""The CPU thread policy (:mod:`sctmot.threads`): the command line's OpenMP pool waits passively."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

PROBE = "import os, sys; {pre}from sctmot.threads import passive_openmp; print(passive_openmp())"


def _run(code: str, **env: str) -> str:
    base = {k: v for k, v in os.environ.items() if k != "OMP_WAIT_POLICY"}
    out = subprocess.run([sys.executable, "-c", code], env={**base, **env}, capture_output=True, text=True, check=True)
    return out.stdout.strip().splitlines()[-1]


@pytest.mark.parametrize(
    ("pre", "env", "policy"),
    [
        ("", {}, "PASSIVE"),  # unset, torch not started: set
        ("", {"OMP_WAIT_POLICY": "ACTIVE"}, "ACTIVE"),  # the user's own choice is kept
        ("import torch; ", {}, "None"),  # torch already started: too late, reported as such
    ],
)
def test_passive_openmp(pre, env, policy):
    assert _run(PROBE.format(pre=pre), **env) == policy


def test_the_command_line_sets_the_policy_before_torch_starts():
    code = (
        "import os, sys\nfrom sctmot.cli import main\ntry:\n    main(['--help'])\nexcept SystemExit:\n    pass\n"
        "print(os.environ.get('OMP_WAIT_POLICY'), 'torch' in sys.modules)"
    )
    assert _run(code) == "PASSIVE False"
