"""Regenerate ``vineplan/fit_thresholds.json``: the sharp-corner fit thresholds of the
bundled robots' tip device (default.yaml and long_reach.yaml share it).

    .venv/bin/python tools/fit_thresholds.py        # minutes: one search per probe

Asks :func:`vineplan.manoeuvre.junction_fits` for a sharp 180 deg corner in the widest
pipe below :func:`~vineplan.manoeuvre.trivial_fit_diameter`, which computes the
threshold of every grid diameter from the device's own up, in an empty cache directory,
and writes the resulting table (the same computation a cold cache makes; the file only
saves its minutes).
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
import time
from pathlib import Path


def main() -> int:
    with tempfile.TemporaryDirectory() as tmp:
        os.environ["VINEPLAN_CACHE_DIR"] = tmp
        from vineplan import manoeuvre as mv
        from vineplan.robot import load_robot

        robot = load_robot()
        top = math.ceil(mv.trivial_fit_diameter(robot) * 1e3) - 1
        t0 = time.perf_counter()
        mv.junction_fits(robot, 180, top, top)     # a sharp corner: every threshold up to top
        data = json.loads((Path(tmp) / "junction_fits.json").read_text(encoding="utf-8"))
    out = Path(__file__).resolve().parents[1] / "vineplan" / "fit_thresholds.json"
    out.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n", encoding="utf-8")
    print(f"{out}: {sum(len(v) for v in data.values())} thresholds in "
          f"{time.perf_counter() - t0:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
