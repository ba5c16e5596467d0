"""The CLI's progress bars over the genetic generations: the rate they print is measured.

The bars open once the first generation is done (a refused run draws no bar); that generation
is the bar's start, so the first frame prints no rate ("?gen/s") instead of one generation
done in no time (it printed 155344.59gen/s), and a resumed run's rate counts only its own
generations.
"""

from __future__ import annotations

import re
import time

from overact_pin.cli.reproduce import _Progress
from overact_pin.cli.tune import _ProgressBar

INFO = {"best_deviation_deg": 3.2, "feasible": 30, "evaluated": 40, "front_size": 5}


def _rates(text: str) -> list[str]:
    return re.findall(r"([0-9.?]+)gen/s", text)


def test_reproduce_bar_prints_no_rate_for_the_generation_it_opens_on(capsys):
    progress = _Progress(enabled=True)
    progress("tuning", {"event": "generation", "generation": 1, "generations": 10})
    first = capsys.readouterr().err
    assert " 1/10 " in first and set(_rates(first)) == {"?"}
    time.sleep(0.05)
    progress("tuning", {"event": "generation", "generation": 2, "generations": 10})
    progress.close()
    rates = _rates(capsys.readouterr().err)
    assert rates and all(r == "?" or float(r) < 100.0 for r in rates)  # 1 gen in >= 0.05 s


def test_reproduce_bar_of_a_resumed_run_starts_at_its_generation(capsys):
    progress = _Progress(enabled=True)
    progress("tuning", {"event": "generation", "generation": 6, "generations": 10})
    out = capsys.readouterr().err
    progress.close()
    assert " 6/10 " in out and set(_rates(out)) == {"?"}


def test_tune_bar_prints_no_rate_for_the_generation_it_opens_on(capsys):
    bar = _ProgressBar(10, enabled=True)
    bar(1, 10, INFO)
    first = capsys.readouterr().err
    assert " 1/10 " in first and set(_rates(first)) == {"?"}
    time.sleep(0.05)
    bar(2, 10, INFO)
    bar.close()
    rates = _rates(capsys.readouterr().err)
    assert rates and all(r == "?" or float(r) < 100.0 for r in rates)


def test_disabled_bars_print_nothing(capsys):
    _Progress(enabled=False)("tuning", {"event": "generation", "generation": 1, "generations": 3})
    _ProgressBar(3, enabled=False)(1, 3, INFO)
    assert capsys.readouterr().err == ""
