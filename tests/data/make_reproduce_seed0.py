"""Regenerate ``reproduce_seed0.json``: the key numbers of ``overact-pin reproduce`` at seed 0.

Run from the repository root on the commit whose numbers are the reference::

    python tests/data/make_reproduce_seed0.py            # runs both budgets (~1 min)
    python tests/data/make_reproduce_seed0.py FULL FAST  # or reads two existing output folders

The file keeps every entry of ``results.json`` except the wall-clock timings, for the paper
budget (``full``) and the ``--fast`` budget; ``tests/test_reproduce_reference.py``
compares a fresh run to it to 1e-12.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: Entries of results.json that are not results (wall-clock times, the kernel backend).
VOLATILE = ("timings_s", "backend")


def key_numbers(results_json: Path) -> dict:
    """Return ``results.json`` without the volatile entries."""
    data = json.loads(results_json.read_text(encoding="utf-8"))
    return {k: v for k, v in data.items() if k not in VOLATILE}


def run(out: Path, *extra: str) -> Path:
    """Run ``overact-pin reproduce`` at seed 0 into ``out``; return its results.json."""
    cmd = [sys.executable, "-m", "overact_pin.cli", "reproduce", "--out", str(out),
           "--workers", "2", "--no-progress", *extra]
    subprocess.run(cmd, check=True)
    return out / "results.json"


def main(argv: list[str]) -> None:
    if len(argv) == 2:
        full, fast = (Path(a) / "results.json" for a in argv)
    else:
        tmp = Path(tempfile.mkdtemp())
        full, fast = run(tmp / "full"), run(tmp / "fast", "--fast")
    ref = {"full": key_numbers(full), "fast": key_numbers(fast)}
    (HERE / "reproduce_seed0.json").write_text(json.dumps(ref, indent=1, sort_keys=True) + "\n",
                                               encoding="utf-8")


if __name__ == "__main__":
    main(sys.argv[1:])
