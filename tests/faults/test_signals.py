"""SIGINT / SIGTERM / SIGKILL during ``vrcosim run`` (the default scenario, jacobi)."""
from __future__ import annotations

import os
import signal
import tempfile
import threading
from pathlib import Path

import numpy as np
import pytest

from conftest import assert_clean_csv, run_cli

SEED = 20261215


#: a run far longer than any signal's delay: the default 20 s take about a second of wall
#: time through the native units, so these runs go slowly (0.4 m/s, 240 m on the plate) for
#: 600 s (about half a minute) and are interrupted long before their end; they record every
#: 10th step (fmpy's CSV reader took about a second for the rows of every step)
LONG_RUN = ["--set", "simulation.stop_time=600", "--set", "vehicle.v=0.4",
            "--set", "simulation.output_interval=10"]


def _interrupt_runs(tmp_path, count: int, cached_fmus) -> None:
    rng = np.random.default_rng(SEED)
    for i, delay in enumerate(rng.uniform(0.2, 2.0, size=count)):
        done = run_cli(LONG_RUN, tmp_path / f"run{i}", send=[(float(delay), signal.SIGINT)])
        assert done.returncode == 130, (delay, done.stderr[-2000:])
        assert done.sidecar["status"] == "interrupted"
        assert done.sidecar["signal"] == signal.SIGINT
        assert "interrupted by SIGINT at t = " in done.sidecar["stopped"]
        rows = assert_clean_csv(done)
        assert len(rows) >= 1 and rows["time"][0] == 0.0
        assert "Traceback" not in done.stderr


def test_sigint_at_random_points_exits_130_with_readable_results(tmp_path, cached_fmus):
    _interrupt_runs(tmp_path, 1, cached_fmus)           # 20 in the slow test below


@pytest.mark.slow
def test_sigint_20_times(tmp_path, cached_fmus):
    _interrupt_runs(tmp_path, 20, cached_fmus)


def test_sigterm_exits_143_interrupted(tmp_path, cached_fmus):
    done = run_cli(LONG_RUN, tmp_path / "run", send=[(0.5, signal.SIGTERM)])
    assert done.returncode == 143, done.stderr[-2000:]
    assert done.sidecar["status"] == "interrupted"
    assert "interrupted by SIGTERM" in done.sidecar["stopped"]
    assert_clean_csv(done)


def test_second_sigint_stops_at_once_with_whole_lines(tmp_path, cached_fmus):
    import subprocess
    import sys
    import time

    from conftest import Finished

    out = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "vrcosim.apps.cli", "run", *LONG_RUN,
                             "--out", str(out), "--quiet"],
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 60.0
    while not (out / "results.csv").is_file() and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.3)                                      # rows are being written
    proc.send_signal(signal.SIGINT)
    time.sleep(0.05)                                     # two signals at once count as one
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    done = Finished(proc.returncode, err.decode(), out)
    assert done.returncode == 130
    sidecar = done.sidecar
    assert sidecar["status"] == "interrupted"
    # the second signal lands in the loop or while the results are finished: either way
    # the process ends at once with whole lines and an interrupted sidecar
    assert sidecar["stopped"] == "stopped at once by a second signal" or \
        sidecar["stopped"].startswith("interrupted by SIGINT at t = ")
    rows = done.rows()                                   # every line on disk is whole
    assert all(np.isfinite(rows[n]).all() for n in rows.dtype.names)
    assert len(rows) >= sidecar["rows"]                  # the sidecar counts flushed rows
    assert not (out / ".vrcosim-run.lock").exists()      # the emergency exit released it


def test_sigkill_leaves_readable_csv_and_running_sidecar(tmp_path, cached_fmus):
    # the CSV is flushed every 0.5 s of wall time (results/writer.py): two flushes by then
    done = run_cli(LONG_RUN, tmp_path / "run", send=[(1.2, signal.SIGKILL)])
    assert done.returncode == -signal.SIGKILL
    assert done.sidecar["status"] == "running"
    rows = done.rows()
    assert len(rows) >= 100                              # flushed rows, whole
    assert np.all(np.diff(rows["time"]) > 0)


def test_signal_inside_fmu_calls_never_crashes_in_process(cached_fmus):
    """SIGINT at seeded random instants of an in-process FMU run (most land inside FMU
    code): the run ends interrupted at a communication point, every row finite."""
    from vrcosim.apps.run import simulate
    from vrcosim.scenario import load_scenario

    scenario = load_scenario(None, [])
    rng = np.random.default_rng(SEED)
    for delay in rng.uniform(0.0, 0.5, size=3):
        timers = []

        def start_timer(done, total, delay=float(delay)):     # once the loop runs
            if not timers:
                timers.append(threading.Timer(delay, os.kill, (os.getpid(), signal.SIGINT)))
                timers[0].start()

        recorder = simulate(scenario, "jacobi", progress=start_timer, fmu_paths=cached_fmus)
        timers[0].join()
        assert recorder.info["status"] == "interrupted", recorder.stopped
        assert recorder.stopped.startswith("interrupted by SIGINT at t = ")
        assert np.isfinite(recorder.data[:len(recorder)]).all()
        # no FMU extraction folder of this process is left behind
        assert not list(Path(tempfile.gettempdir()).glob(f"vrcosim-{os.getpid()}-*"))
    # Python's own handler is back after the run
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
