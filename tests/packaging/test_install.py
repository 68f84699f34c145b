"""A plain non-editable install: found packages, models/ and the schema inside, no warnings."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.slow
def test_non_editable_install_has_the_models(tmp_path):
    target = tmp_path / "site"
    build = subprocess.run(
        [sys.executable, "-m", "pip", "install", "--no-deps", "--no-build-isolation",
         "--target", str(target), str(ROOT)],
        check=True, cwd=tmp_path, capture_output=True, text=True,
    )
    assert "Warning" not in build.stdout + build.stderr.replace("WARNING: Location", ""), \
        build.stdout + build.stderr  # e.g. "Package 'vineplan.schemas' is absent from packages"
    code = (
        "import vineplan, vineplan.robot as r, vineplan.network.io as io;"
        f"assert vineplan.__file__.startswith({str(target)!r}), vineplan.__file__;"
        "rob = vineplan.load_robot();"
        "net = vineplan.load_network('maze2d');"
        "print(round(rob.r_eff * 1000, 1), r.default_robot_path().parent.name, len(net.pipes),"
        " io.network_schema()['title'].split()[0])"
    )
    out = subprocess.run([sys.executable, "-c", code], check=True, cwd=tmp_path,
                         capture_output=True, text=True, env={"PYTHONPATH": str(target), "PATH": ""})
    assert out.stdout.split() == ["88.3", "robots", "15", "vineplan"]
