"""models/ ships inside the package: a plain non-editable install can load the bundled robot."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_non_editable_install_has_the_models(tmp_path):
    target = tmp_path / "site"
    subprocess.run(
        [sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-build-isolation",
         "--target", str(target), str(ROOT)],
        check=True, cwd=tmp_path, capture_output=True, text=True,
    )
    code = (
        "import vineplan, vineplan.robot as r;"
        f"assert vineplan.__file__.startswith({str(target)!r}), vineplan.__file__;"
        "rob = vineplan.load_robot();"
        "print(round(rob.r_eff * 1000, 1), r.default_robot_path().parent.name)"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path,
                         capture_output=True, text=True, env={"PYTHONPATH": str(target), "PATH": ""})
    assert out.stdout.split() == ["88.3", "robots"]
