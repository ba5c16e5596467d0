"""Write the README's results table from ``results.json`` of the full-budget run.

The table between ``<!-- results-table -->`` and ``<!-- /results-table -->`` in README.md is
generated, not typed: every number comes from a ``results.json`` written by
``overact-pin reproduce`` (the paper budget, seed 0)::

    overact-pin reproduce --out overact_pin_out --workers 2
    python tools/readme_table.py overact_pin_out/results.json          # rewrite README.md
    python tools/readme_table.py overact_pin_out/results.json --check  # exit 1 if it differs

The CMG cluster's section (between ``<!-- cmg-table -->`` and ``<!-- /cmg-table -->``) comes
from ``tests/data/reproduce_cmg.json`` (written by ``tests/data/make_reproduce_cmg.py``: the
full-budget ``reproduce --robot cmg_pyramid``, its wall time and the machine load)::

    python tools/readme_table.py tests/data/reproduce_cmg.json --cluster

``tests/test_readme_table.py`` checks the README against the pinned seed-0 reference and, in a
slow test, against a fresh full-budget run.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
from typing import Any

README = Path(__file__).resolve().parents[1] / "README.md"
BEGIN, END = "<!-- results-table -->", "<!-- /results-table -->"
#: Markers of the CMG cluster's table (``--cluster``: from ``tests/data/reproduce_cmg.json``).
CMG_BEGIN, CMG_END = "<!-- cmg-table -->", "<!-- /cmg-table -->"
LAWS = {"ekf": "EKF (tuned)", "pinv": "pseudo-inverse", "sr_dither": "SR inverse + dither"}


def render_table(s: dict[str, Any]) -> str:
    """Return the README's results section (budget line and table) for the summary ``s``."""
    t, o, i, d, c = s["tuning"], s["open_loop"], s["identification"], s["design"], \
        s["closed_loop"]
    oc, od, paper = o["chosen"], o["untuned_default"], s["paper"]
    from overact_pin.maneuvers import ManeuverSuite

    speed = s["config"]["suite"]["speed"]
    speed_text = f"{speed if speed is not None else ManeuverSuite().speed:g}"
    lines = [
        f"`overact-pin reproduce` (NSGA-II {t['generations']} × {t['population']}"
        + (" (the paper budget)" if (t["generations"], t["population"]) ==
           (paper["generations"], paper["population"]) else "")
        + f", N = {oc['directions']} directions, V = {speed_text} m/s, seed "
        f"{s['config']['ga']['seed']}; numbers from its `results.json`):",
        "",
        "| | paper | overact_pin |",
        "|---|---|---|",
        f"| max direction deviation, chosen allocator | not printed (Fig 6) | "
        f"{oc['max_deviation_deg']:.2f}° (untuned default: {od['max_deviation_deg']:.0f}°) |",
        f"| mean time to saturation | not printed (Fig 6) | "
        f"{oc['mean_time_to_saturation_s']:.3f} s (untuned default: "
        f"{od['mean_time_to_saturation_s']:.3f} s) |",
        f"| identified t1, t2 [1/s] | Fig 8 | t1 ∈ [{i['t1_bounds_per_s'][0]:.1f}, "
        f"{i['t1_bounds_per_s'][1]:.1f}], t2 ∈ [{i['t2_bounds_per_s'][0]:.1f}, "
        f"{i['t2_bounds_per_s'][1]:.1f}] |",
        f"| c_max | {paper['c_max']} | {d['c_max_used']:.3f} |",
        f"| robust PI K(s) | {paper['kp']} + {paper['ki']}/s | {d['kp']:.2f} + "
        f"{d['ki_per_s']:.2f}/s (‖S/S_des‖∞ = {d['gamma_perf']:.3f}, ‖T_c‖∞ = "
        f"{d['gamma_coupling']:.3f} < 1/c_max) |",
        f"| closed-loop path deviation, worst direction | \"very limited\" (Fig 12) | "
        f"{1e3 * c['max_path_deviation_closed_m']:.1f} mm (open loop: "
        f"{1e3 * c['max_path_deviation_open_m']:.1f} mm) |",
    ]
    return "\n".join(lines)


def render_cluster_table(ref: dict[str, Any]) -> str:
    """Return the README's CMG section for ``reproduce_cmg.json`` (results and timing)."""
    s, run = ref["results"], ref["run"]
    t, o, i, d = s["tuning"], s["open_loop"]["chosen"], s["identification"], s["design"]
    slews = s["closed_loop"]["slews"]
    load = "–".join(f"{x:.1f}" for x in (run["load_average_before"][0],
                                         run["load_average_after"][0]))
    lines = [
        f"`overact-pin reproduce --robot cmg_pyramid` (NSGA-II {t['generations']} × "
        f"{t['population']}, N = {o['directions']} directions on the sphere, seed "
        f"{s['config']['ga']['seed']}) took {run['wall_time_s']:.0f} s with --workers "
        f"{run['workers']} on the shared 2-core machine (load average {load}); numbers from its "
        "`results.json`:",
        "",
        f"- chosen EKF: max direction deviation {o['max_deviation_deg']:.2f}°, mean time to "
        f"saturation {o['mean_time_to_saturation_s']:.3f} s;",
        f"- allocator + gimbal loops identified: t1 ∈ [{i['t1_bounds_per_s'][0]:.1f}, "
        f"{i['t1_bounds_per_s'][1]:.1f}], t2 ∈ [{i['t2_bounds_per_s'][0]:.1f}, "
        f"{i['t2_bounds_per_s'][1]:.1f}] 1/s, c_max = {d['c_max_used']:.3g};",
        f"- attitude PD by structured H∞: k̂p = {d['kp_hat_per_s2']:.3f} 1/s², k̂d = "
        f"{d['kd_hat_per_s']:.3f} 1/s (γ = {d['gamma']:.3f}, coupling {d['coupling']:.3g}, "
        f"margins {d['margins']:.3f}).",
        "",
        "| slew | " + " | ".join(LAWS.values()) + " |",
        "|---|---|---|---|",
    ]
    for name, label in (("slew_30deg", "30° about x from δ = 0"),
                        ("singular_slew", "30° from the elliptic singularity")):
        cells = []
        for law in LAWS:
            r = slews[name]["laws"][law]
            cells.append(f"{r['slew_time_s']:.2f} s, {r['max_torque_error_Nm']:.2f} N m"
                         if r["completed"] else
                         f"not completed ({r['final_pointing_error_deg']:.1f}° left)")
        lines.append(f"| {label} | " + " | ".join(cells) + " |")
    lines += ["", "(slew time to 0.1°, and the worst torque error ‖A δ̇ − ḣ_d‖.)"]
    return "\n".join(lines)


def replace_between_markers(text: str, table: str, begin: str = BEGIN, end: str = END) -> str:
    """Return ``text`` with the part between ``begin`` and ``end`` set to ``table``."""
    if text.count(begin) != 1 or text.count(end) != 1 or text.index(begin) > text.index(end):
        raise ValueError(f"README must hold {begin} once, then {end} once")
    head, rest = text.split(begin)
    _, tail = rest.split(end)
    return f"{head}{begin}\n{table}\n{end}{tail}"


def readme_table(text: str, begin: str = BEGIN, end: str = END) -> str:
    """Return the generated part of the README ``text`` (between the markers)."""
    return text.split(begin)[1].split(end)[0].strip("\n")


def main(argv: list[str] | None = None) -> int:
    """Rewrite (or ``--check``) the README's table from a ``results.json``."""
    sys.path.insert(0, str(README.parent / "src"))
    from overact_pin._io import read_json

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("results", help="results.json of the full-budget reproduce run")
    parser.add_argument("--readme", default=str(README), help="README.md to update")
    parser.add_argument("--check", action="store_true",
                        help="do not write: exit 1 if the README's table differs")
    parser.add_argument("--cluster", action="store_true",
                        help="RESULTS is tests/data/reproduce_cmg.json: write the CMG table")
    args = parser.parse_args(argv)
    data = read_json(args.results, what="results file")
    path = Path(args.readme)
    text = path.read_text(encoding="utf-8")
    if args.cluster:
        new = replace_between_markers(text, render_cluster_table(data), CMG_BEGIN, CMG_END)
    else:
        new = replace_between_markers(text, render_table(data))
    if args.check:
        if new != text:
            print(f"{path}: the results table differs from {args.results}", file=sys.stderr)
            return 1
        return 0
    path.write_text(new, encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
