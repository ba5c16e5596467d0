"""Regenerate ``reproduce_cmg.json``: ``overact-pin reproduce --robot cmg_pyramid`` at seed 0.

Run from the repository root on the commit whose numbers are the reference::

    python tests/data/make_reproduce_cmg.py          # the paper budget, --workers 2 (minutes)
    python tests/data/make_reproduce_cmg.py OUT      # or read an existing output folder

The file keeps the run's whole ``results.json`` (its ``timings_s`` included: the README states
the run's wall time) and the machine's load average before and after the run
(``os.getloadavg``: the machine is shared). ``tests/test_readme_table.py`` ties the README's
CMG table to it, and, in a slow test, a fresh run's numbers (all but the timings).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def run(out: Path) -> dict:
    """Run the full-budget cluster reproduce into ``out``; return the timing record."""
    cmd = [sys.executable, "-m", "overact_pin.cli", "reproduce", "--robot", "cmg_pyramid",
           "--out", str(out), "--workers", "2", "--no-progress"]
    before = os.getloadavg()
    start = time.perf_counter()
    subprocess.run(cmd, check=True)
    wall = time.perf_counter() - start
    return {"wall_time_s": wall, "load_average_before": list(before),
            "load_average_after": list(os.getloadavg()), "workers": 2}


def main(argv: list[str]) -> None:
    if argv:
        out, timing = Path(argv[0]), {}
    else:
        out = Path(tempfile.mkdtemp()) / "cmg"
        timing = run(out)
    results = json.loads((out / "results.json").read_text(encoding="utf-8"))
    ref = {"results": results, "run": timing}
    (HERE / "reproduce_cmg.json").write_text(json.dumps(ref, indent=1, sort_keys=True) + "\n",
                                             encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1:])
