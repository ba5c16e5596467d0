"""Worker-process hygiene: the ``__main__`` guard check and workers that die with their parent."""

from __future__ import annotations

import os
import runpy
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from overact_pin._workers import check_main_guard, pool_context, unguarded_line, watch_parent
from overact_pin.exceptions import InvalidInput, OveractError

GUARD = 'if __name__ == "__main__":'

#: A user's script; backend="numpy" evaluates on worker processes (with numba the planar
#: arm's EKF would run as the one compiled kernel on threads instead).
TUNE = """\
import sys
from overact_pin import Robot
from overact_pin.maneuvers import ManeuverSuite
from overact_pin.tuning import tune_allocator
print("script body runs", flush=True)

def run(generations):
    res = tune_allocator(Robot.planar_3r(), ManeuverSuite(n_directions=4),
                         generations=generations, population=4, workers=2, backend="numpy",
                         progress=lambda g, *_: print("generation", g, flush=True))
    print("done", len(res.individuals), flush=True)

{call}
"""


def _env() -> dict[str, str]:
    env = os.environ.copy()
    src = str(Path(__file__).resolve().parents[1] / "src")
    env["PYTHONPATH"] = os.pathsep.join([src, env.get("PYTHONPATH", "")])
    return env


@pytest.mark.parametrize(("source", "line", "unguarded"), [
    ("run()\n", 1, True),
    (f"{GUARD}\n    run()\n", 2, False),
    ("if '__main__' == __name__:\n    run()\n", 2, False),
    (f"{GUARD}\n    pass\nelse:\n    run()\n", 4, True),
    ("if __name__ != '__main__':\n    run()\n", 2, True),
    ("def f():\n    run()\n\nf()\n", 4, True),
    ("import helper\n", 1, True),
    ("x = (1 +\n     run())\n", 2, True),
    ("def broken(:\n", 1, False),  # unparsable: no verdict, counted as guarded
])
def test_unguarded_line(tmp_path, source, line, unguarded):
    path = tmp_path / "s.py"
    path.write_text(source)
    assert unguarded_line(path, line) is unguarded


def test_missing_file_counts_as_guarded(tmp_path):
    assert unguarded_line(tmp_path / "absent.py", 1) is False


def test_nothing_to_check_for_one_worker_or_fork():
    check_main_guard("f", 1, "spawn")
    check_main_guard("f", 4, "fork")
    assert pool_context("spawn").get_start_method() == "spawn"
    assert pool_context().get_start_method() in ("forkserver", "spawn")


def test_a_call_from_a_workers_reimport_of_the_script_is_refused(tmp_path):
    """In a child, the script runs as ``__mp_main__``: a parallel call from it is refused."""
    script = tmp_path / "user.py"
    script.write_text("from overact_pin._workers import check_main_guard\n"
                      "check_main_guard('tune_allocator', 2, 'spawn')\n")
    with pytest.raises(InvalidInput, match="while a worker process was importing your script"):
        runpy.run_path(str(script), run_name="__mp_main__")
    runpy.run_path(str(script), run_name="some_module")  # an ordinary import: nothing


def test_watch_parent_does_nothing_in_the_main_process():
    watch_parent()


def test_script_without_main_guard_gets_one_clear_error(tmp_path):
    """Issue 10 item 6: the script body ran three times and ended in four tracebacks."""
    script = tmp_path / "user_script.py"
    script.write_text(TUNE.format(call="run(1)"))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=300, env=_env(), cwd=tmp_path, check=False)
    assert out.returncode != 0
    assert out.stdout.count("script body runs") == 1  # no child re-ran it
    assert out.stderr.count("Traceback") == 1, out.stderr
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("overact_pin.exceptions.InvalidInput: tune_allocator(workers=2)")
    assert GUARD in last and str(script) in last and "(line 13)" in last


def test_the_error_is_an_overact_error_in_process(tmp_path):
    """The same check through the API: a frame of ``__main__`` at an unguarded line."""
    script = tmp_path / "user.py"
    script.write_text("import sys\nfrom overact_pin._workers import check_main_guard\n"
                      "try:\n    check_main_guard('tune_allocator', 2, 'forkserver')\n"
                      "except Exception as e:\n    print(type(e).__name__, isinstance(e, "
                      "ValueError))\n    sys.exit(3)\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=60, env=_env(), check=False)
    assert out.returncode == 3 and out.stdout.split() == ["InvalidInput", "True"], out.stderr
    assert issubclass(InvalidInput, OveractError)


@pytest.mark.slow
def test_guarded_script_runs_in_parallel(tmp_path):
    script = tmp_path / "user_script.py"
    script.write_text(TUNE.format(call=f"{GUARD}\n    run(1)"))
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=300, env=_env(), cwd=tmp_path, check=False)
    assert out.returncode == 0 and "done 4" in out.stdout, out.stderr


def _session(sid: int) -> list[int]:
    """Pids of the live (not zombie) processes of session ``sid``."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            state = (entry / "stat").read_text().rsplit(")", 1)[1].split()[0]
            if os.getsid(int(entry.name)) == sid and state != "Z":
                pids.append(int(entry.name))
        except (OSError, IndexError):
            continue
    return pids


@pytest.mark.slow
@pytest.mark.skipif(not Path("/proc").is_dir(), reason="needs /proc")
def test_workers_exit_when_the_tuning_process_is_killed(tmp_path):
    """Issue 10 item 7: after kill -9 of ``tune`` its fork server and workers stayed alive."""
    script = tmp_path / "user_script.py"
    script.write_text(TUNE.format(call=f"{GUARD}\n    run(10000)"))
    proc = subprocess.Popen([sys.executable, str(script)], stdout=subprocess.PIPE,
                            stderr=subprocess.DEVNULL, text=True, env=_env(), cwd=tmp_path,
                            start_new_session=True)
    try:
        assert proc.stdout is not None
        for line in proc.stdout:
            if line.startswith("generation"):
                break
        children = [p for p in _session(proc.pid) if p != proc.pid]
        assert len(children) >= 3  # fork server and two workers (and the resource tracker)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        deadline = time.monotonic() + 10.0
        while _session(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.2)
        assert _session(proc.pid) == []
    finally:
        for pid in _session(proc.pid):  # never leave a process behind, even on failure
            os.kill(pid, signal.SIGKILL)
        if proc.stdout is not None:
            proc.stdout.close()


def test_examples_in_the_docstrings_run():
    import doctest

    from overact_pin import _workers

    result = doctest.testmod(_workers)
    assert result.attempted >= 5 and result.failed == 0


def test_unguarded_reproduce_on_worker_processes_is_refused_before_its_folder(tmp_path):
    """With numba the CMG cluster's tuning runs on worker processes (no one-kernel path)."""
    script = tmp_path / "user_reproduce.py"
    script.write_text(
        "from overact_pin.pipeline import GAConfig, ReproduceConfig, SuiteConfig, reproduce\n"
        "from overact_pin.robot_spec import RobotSpec\n"
        "cfg = ReproduceConfig(robot=RobotSpec(builtin='cmg_pyramid'),\n"
        "                      suite=SuiteConfig(n_directions=4), ga=GAConfig(generations=1,\n"
        "                                                                     population=4))\n"
        "reproduce(cfg, 'run_out', workers=2)\n")
    out = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                         timeout=300, env=_env(), cwd=tmp_path, check=False)
    assert out.returncode != 0
    last = out.stderr.strip().splitlines()[-1]
    assert last.startswith("overact_pin.exceptions.InvalidInput: reproduce(workers=2)"), last
    assert GUARD in last and "(line 6)" in last
    assert not (tmp_path / "run_out").exists()  # refused before the folder was made
