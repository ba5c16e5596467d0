"""The CLI's garbage-collector handling (cli.collector): only a process about to end freezes."""

from __future__ import annotations

import argparse
import contextlib
import gc
import io
import subprocess
import sys

import pytest

from overact_pin.cli import collector, main


@pytest.fixture
def restore_gc():
    enabled = gc.isenabled()
    yield
    gc.unfreeze()  # the test process goes on: its heap must stay collectable
    (gc.enable if enabled else gc.disable)()


def test_program_imports_pause_the_collector_then_freeze(restore_gc):
    gc.enable()
    before = gc.get_freeze_count()
    with collector.imports(argparse.Namespace(as_program=True)):
        assert not gc.isenabled()
        imported = [object() for _ in range(10)]
    assert gc.isenabled()
    assert gc.get_freeze_count() >= before + len(imported)


def test_called_from_python_the_collector_is_left_alone(restore_gc):
    gc.enable()
    before = gc.get_freeze_count()
    for args in (argparse.Namespace(), argparse.Namespace(as_program=False)):
        with collector.imports(args):
            assert gc.isenabled()
    assert gc.get_freeze_count() == before


def test_a_paused_collector_stays_paused(restore_gc):
    gc.disable()
    with collector.imports(argparse.Namespace(as_program=True)):
        pass
    assert not gc.isenabled()


def test_main_with_argv_does_not_freeze_the_callers_heap(restore_gc):
    before = gc.get_freeze_count()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        assert main(["reproduce", "--workers", "0"]) == 2  # refused after the imports
    assert gc.get_freeze_count() == before


def test_program_run_freezes_before_it_exits():
    code = ("import gc, sys; from overact_pin.cli import main; sys.argv = ['overact-pin', "
            "'reproduce', '--workers', '0']; rc = main(); print(rc, gc.get_freeze_count() > 0)")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    assert done.stdout.split() == ["2", "True"]
    assert "--workers 0: expected an integer >= 1" in done.stderr
