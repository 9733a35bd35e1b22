"""The sweep's results database and what rests on it (issues 11 item 5 and 17): run keys
that cover the metric settings and the code, tables that are never overwritten when they
cannot be read, the folder lock, SIGKILL and resume, blown-up runs recorded as failed,
bounded submission, FMU instances reused with fmi2Reset, the stability-check cache, and
Monte Carlo replicates with per-cell statistics checked against numpy.

Runs use the in-process ``monolithic`` master with 0.2-0.3 s of simulated time; the
engine-only tests use a fast stand-in run function.
"""
from __future__ import annotations

import csv
import json
import math
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import cloudpickle
import numpy as np
import pytest

from vrcosim.analysis.metrics import default_transient
from vrcosim.apps import sweep as sw
from vrcosim.apps.sweep import spec as sw_spec
from vrcosim.apps.run import simulate
from vrcosim.scenario import load_scenario

REPO = Path(__file__).resolve().parents[1]
# the stand-in run functions below travel to the workers by value
cloudpickle.register_pickle_by_value(sys.modules[__name__])


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


def read_csv_table(path: Path) -> list[dict]:
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def rms_after(rec, transient: float) -> float:
    a = rec["vehicle.a_b"][rec["time"] >= transient - 1e-12]
    return float(np.sqrt(np.mean(a * a)))


@pytest.fixture(scope="module")
def client():
    from distributed import Client

    cluster = sw.local_cluster(2)
    c = Client(cluster)
    try:
        yield c
    finally:
        c.close()
        cluster.close()


SMALL = """
[sweep]
metrics = ["rms_a_b"]
{extra}
[set]
"simulation.stop_time" = 0.2
"simulation.master" = "monolithic"
[axes]
"vehicle.B0" = [0.002, 0.004]
"""


# ----------------------------------------------------------------------- run keys
def test_changed_transient_recomputes_and_matches_a_fresh_run(tmp_path, client):
    out = tmp_path / "out"
    first = sw.load_sweep(write(tmp_path / "a.toml", SMALL.format(extra="transient = 0.1")))
    r1 = sw.run_sweep(first, out, client=client, progress=False, plot=False)
    assert (r1.computed, r1.done) == (2, 2)
    second = sw.load_sweep(write(tmp_path / "b.toml", SMALL.format(extra="transient = 0.15")))
    assert {r.hash for r in second.runs} == {r.hash for r in first.runs}   # same scenarios
    assert not {r.key for r in second.runs} & {r.key for r in first.runs}  # other keys
    r2 = sw.run_sweep(second, out, client=client, progress=False, plot=False)
    assert (r2.computed, r2.skipped) == (2, 0)
    rows = read_csv_table(out / sw.TABLE_CSV)
    for row in rows:
        scen = load_scenario("paper", ["simulation.stop_time=0.2", "simulation.master=monolithic",
                                       f"vehicle.B0={float(row['vehicle.B0'])!r}"])
        assert float(row["rms_a_b"]) == pytest.approx(rms_after(simulate(scen), 0.15), rel=1e-12)
        assert row["key"] in {r.key for r in second.runs}
    # both sweeps' rows stay in the database; the export holds the current sweep's
    with sqlite3.connect(out / sw.DATABASE) as conn:
        assert conn.execute("SELECT COUNT(*) FROM runs").fetchone()[0] == 4
    exported = json.loads((out / sw.TABLE_JSON).read_text())
    assert exported["sweep"]["transient"] == 0.15
    assert [r["key"] for r in exported["runs"]] == [r.key for r in second.runs]
    # the default transient written out equals it omitted: same keys, nothing recomputed
    default = default_transient(0.2)
    implicit = sw.load_sweep(write(tmp_path / "c.toml", SMALL.format(extra="")))
    explicit = sw.load_sweep(write(tmp_path / "d.toml", SMALL.format(extra=f"transient = {default!r}")))
    assert [r.key for r in implicit.runs] == [r.key for r in explicit.runs]


def test_key_covers_master_and_code_version(tmp_path, client, monkeypatch):
    base = sw.load_sweep(write(tmp_path / "a.toml", SMALL.format(extra="")))
    jac = sw.parse_sweep({"sweep": {"metrics": ["rms_a_b"]},
                          "set": {"simulation.stop_time": 0.2, "simulation.master": "jacobi"},
                          "axes": {"vehicle.B0": [0.002, 0.004]}})
    assert not {r.key for r in jac.runs} & {r.key for r in base.runs}
    out = tmp_path / "out"
    sw.run_sweep(base, out, client=client, progress=False, plot=False)
    # other code on the client: new keys; and workers running other code refuse the runs
    monkeypatch.setattr(sw_spec, "code_version", lambda: "0123456789abcdef")
    other = sw.load_sweep(tmp_path / "a.toml")
    assert other.code == "0123456789abcdef"
    assert not {r.key for r in other.runs} & {r.key for r in base.runs}
    result = sw.run_sweep(other, out, client=client, progress=False, plot=False)
    assert (result.computed, result.failed) == (2, 2)
    assert all("code version" in rec["error"] for rec in result.records.values())


# ----------------------------------------------------------------------- table safety
LEGACY = {
    "truncated": '{"sweep": {"metrics": ["rms_a_b"]}, "runs": [{"hash": "ab',
    "empty list": "[]",
    "metrics null": '{"runs": [{"hash": "x", "status": "done", "metrics": null}]}',
    "foreign": '{"name": "some other program", "version": 3}',
}


@pytest.mark.parametrize("case", sorted(LEGACY))
def test_old_or_foreign_results_json_is_refused_and_kept(tmp_path, case, capsys):
    f = write(tmp_path / "s.toml", SMALL.format(extra=""))
    out = tmp_path / "out"
    out.mkdir()
    old = write(out / sw.TABLE_JSON, LEGACY[case])
    csv_text = "run,hash,status\n0,x,done\n"
    write(out / sw.TABLE_CSV, csv_text)
    assert sw.main([str(f), "--out", str(out), "--quiet", "--no-plots"]) == 2
    err = capsys.readouterr().err
    assert str(old) in err and "--force" in err and "not imported" in err
    assert old.read_text() == LEGACY[case] and (out / sw.TABLE_CSV).read_text() == csv_text
    assert not (out / sw.DATABASE).exists()


def test_force_moves_old_tables_aside(tmp_path, client):
    f = write(tmp_path / "s.toml", SMALL.format(extra=""))
    out = tmp_path / "out"
    out.mkdir()
    write(out / sw.TABLE_CSV, "run,hash\n")
    s = sw.load_sweep(f)
    with pytest.raises(sw.SweepTableError, match="results.csv"):
        sw.run_sweep(s, out, client=client, progress=False, plot=False)
    result = sw.run_sweep(s, out, client=client, progress=False, plot=False, force=True)
    assert result.done == 2
    moved = list(out.glob("results.csv.bad-*"))
    assert len(moved) == 1 and moved[0].read_text() == "run,hash\n"


def _broken_databases(tmp_path: Path, good: Path) -> dict[str, bytes]:
    foreign = tmp_path / "foreign.sqlite"
    with sqlite3.connect(foreign) as conn:
        conn.execute("CREATE TABLE customers (id INTEGER, name TEXT)")
    raw = good.read_bytes()
    return {"garbage": b"this is not a database at all\n" * 50,
            "truncated": raw[: len(raw) // 2],
            "foreign": foreign.read_bytes()}


def test_unreadable_database_is_never_overwritten(tmp_path, client, capsys):
    f = write(tmp_path / "s.toml", SMALL.format(extra=""))
    s = sw.load_sweep(f)
    good = tmp_path / "good"
    sw.run_sweep(s, good, client=client, progress=False, plot=False)
    assert not (good / (sw.DATABASE + "-wal")).exists() or \
        (good / (sw.DATABASE + "-wal")).stat().st_size == 0
    for case, blob in _broken_databases(tmp_path, good / sw.DATABASE).items():
        out = tmp_path / case
        out.mkdir()
        (out / sw.DATABASE).write_bytes(blob)
        with pytest.raises(sw.SweepTableError) as info:
            sw.run_sweep(s, out, client=client, progress=False, plot=False)
        assert str(out / sw.DATABASE) in str(info.value) and "--force" in str(info.value), case
        assert (out / sw.DATABASE).read_bytes() == blob, case
        assert not (out / sw.TABLE_CSV).exists()
        assert sw.main([str(f), "--out", str(out), "--export"]) == 2
        assert str(out / sw.DATABASE) in capsys.readouterr().err
    out = tmp_path / "garbage"
    result = sw.run_sweep(s, out, client=client, progress=False, plot=False, force=True)
    assert result.done == 2
    moved = list(out.glob(sw.DATABASE + ".bad-*"))
    assert len(moved) == 1 and moved[0].read_bytes().startswith(b"this is not a database")


# ----------------------------------------------------------------------- lock
def test_second_sweep_is_kept_out_by_the_lock(tmp_path, client, capsys):
    f = write(tmp_path / "s.toml", SMALL.format(extra=""))
    out = tmp_path / "out"
    out.mkdir()
    holder = subprocess.Popen(
        [sys.executable, "-c", "import sys, time; from vrcosim.apps.sweep.table import SweepLock; "
         f"lock = SweepLock({str(out)!r}); print('locked', flush=True); sys.stdin.read()"],
        cwd=REPO, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    try:
        assert holder.stdout.readline().strip() == "locked"
        assert sw.main([str(f), "--out", str(out), "--quiet", "--no-plots"]) == 2
        err = capsys.readouterr().err
        assert f"PID {holder.pid}" in err and str(out) in err
        assert not (out / sw.DATABASE).exists()
    finally:
        holder.communicate("")   # end of stdin: the holder exits and the kernel drops the lock
    assert holder.returncode == 0
    result = sw.run_sweep(sw.load_sweep(f), out, client=client, progress=False, plot=False)
    assert result.done == 2


# ----------------------------------------------------------------------- SIGKILL + resume
# slow (15 s: a sweep process and its cluster, then the resume on another): the quick suite
# resumes an interrupted sweep in tests/faults/test_sweep_faults.py (SIGTERM: the finished
# runs reused, the rest computed); this one adds that a SIGKILL loses only runs in flight
@pytest.mark.slow
def test_sigkilled_sweep_resumes_losing_only_runs_in_flight(tmp_path):
    f = write(tmp_path / "kill.toml", """
[sweep]
metrics = ["rms_a_b"]
[set]
"simulation.stop_time" = 1.5
"simulation.master" = "monolithic"
[axes]
"vehicle.B0" = [0.002, 0.003, 0.004, 0.005, 0.006, 0.007]
""")
    out = tmp_path / "out"
    proc = subprocess.Popen([sys.executable, "-m", "vrcosim.apps.sweep", str(f), "--out", str(out),
                             "--workers", "2", "--quiet"], cwd=REPO, start_new_session=True,
                            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    before = []
    try:
        deadline = time.time() + 90
        while time.time() < deadline and proc.poll() is None and len(before) < 2:
            time.sleep(0.05)
            try:
                with sqlite3.connect(f"file:{out / sw.DATABASE}?mode=ro", uri=True) as conn:
                    before = conn.execute("SELECT key, finished_at FROM runs").fetchall()
            except sqlite3.Error:
                before = []
        assert 2 <= len(before) < 6
    finally:
        os.killpg(proc.pid, signal.SIGKILL)   # the client and its cluster, without warning
        proc.wait()
    with sqlite3.connect(out / sw.DATABASE) as conn:
        after_kill = dict(conn.execute("SELECT key, finished_at FROM runs").fetchall())
    assert set(dict(before)) <= set(after_kill) and len(after_kill) < 6
    s = sw.load_sweep(f)
    result = sw.run_sweep(s, out, workers=2, progress=False, plot=False)
    assert result.skipped == len(after_kill) and result.computed == 6 - len(after_kill)
    final = {rec["key"]: rec for rec in result.records.values()}
    assert len(final) == 6 and all(r["status"] == "done" for r in final.values())
    for key, finished in after_kill.items():   # not recomputed
        assert final[key]["finished_at"] == finished


# ----------------------------------------------------------------------- blown-up runs
def test_blown_up_and_nan_metric_runs_are_failed_not_done():
    blow = load_scenario("paper", ["simulation.master=monolithic", "vehicle.beta1=1000",
                                   "vehicle.B0=0.05", "simulation.stop_time=0.5"])
    with np.errstate(all="ignore"):
        rec = sw.execute_run(blow, ["rms_a_b", "max_F"], None, False, None)
        raw = simulate(blow)
    assert raw.info["status"] == "stopped" and raw.info["nonfinite"]   # the run does blow up
    assert np.isfinite(raw.data[:len(raw)]).all()          # ... and keeps its finite rows
    assert rec["status"] == "failed" and rec["metrics"] == {}
    assert "non-finite output" in rec["error"] and "blew up" in rec["error"]
    # a window past the end gives NaN metrics: failed, not done
    short = load_scenario("paper", ["simulation.master=monolithic", "simulation.stop_time=0.2"])
    with np.errstate(all="ignore"):
        rec = sw.execute_run(short, ["rms_a_b"], 10.0, False, None)
    assert rec["status"] == "failed" and "rms_a_b = nan" in rec["error"]


# ----------------------------------------------------------------------- bounded window
def fast_run(scenario, metrics, transient, keep_series, fmu_key, code, reuse_units):
    """A stand-in for execute_run: 20 ms of sleep, a metric that identifies the run."""
    time.sleep(0.02)
    return {"status": "done", "metrics": {m: float(scenario.vehicle.B0) for m in metrics},
            "error": "", "wall_time_s": 0.02, "worker": None, "pid": os.getpid()}


def test_submission_window_bounds_the_futures_in_flight(tmp_path, client):
    n = 60
    s = sw.parse_sweep({"sweep": {"metrics": ["rms_a_b"]},
                        "set": {"simulation.stop_time": 0.2, "simulation.master": "monolithic"},
                        "axes": {"vehicle.B0": [0.001 + 1e-5 * i for i in range(n)]}})
    window = 2 * sum(client.nthreads().values())
    submitted, held = [], []

    def spy_submit(*args, **kwargs):   # counts what reaches the client, whoever sends it
        submitted.append(kwargs.get("key"))
        return type(client).submit(client, *args, **kwargs)

    def count(rec):   # submitted and not yet recorded (this record counted as recorded)
        held.append(len(submitted) - (len(held) + 1))

    client.submit = spy_submit
    try:
        result = sw.run_sweep(s, tmp_path / "out", client=client, progress=False, plot=False,
                              window_per_thread=2, run_function=fast_run, on_record=count,
                              batch=1)
    finally:
        del client.submit
    assert result.done == n and len(held) == n and len(set(submitted)) == n
    assert max(held) <= window
    assert held[0] == window          # the window is used, not a run at a time
    assert held[-1] == 0 and result.max_in_flight == window
    rows = read_csv_table(tmp_path / "out" / sw.TABLE_CSV)
    assert [float(r["rms_a_b"]) for r in rows] == [r.scenario.vehicle.B0 for r in s.runs]


def test_short_runs_are_batched_into_tasks(tmp_path, client):
    from vrcosim.apps.sweep.engine import MAX_BATCH, TASK_STEPS

    stops = [0.05] * 40 + [2.0] * 3 + [0.3] * 7      # 50, 2000 and 300 steps of 1 ms
    s = sw.parse_sweep({"sweep": {"metrics": ["rms_a_b"], "combine": "zip"},
                        "set": {"simulation.master": "monolithic"},
                        "axes": {"simulation.stop_time": stops,
                                 "vehicle.B0": [0.001 + 1e-5 * i for i in range(len(stops))]}})
    sizes = [len(b) for b in sw.batches(s.runs)]
    assert sum(sizes) == len(stops)
    assert sizes == [MAX_BATCH, MAX_BATCH, 8, 1, 1, 1, 3, 3, 1]   # <= TASK_STEPS steps, <= 16 runs
    assert TASK_STEPS == 1000 and [len(b) for b in sw.batches(s.runs, 4)] == [4] * 12 + [2]
    keys = []

    def spy_submit(*args, **kwargs):
        keys.append(kwargs["key"])
        return type(client).submit(client, *args, **kwargs)

    client.submit = spy_submit
    try:
        result = sw.run_sweep(s, tmp_path / "out", client=client, progress=False, plot=False,
                              run_function=fast_run)
    finally:
        del client.submit
    # in the engine the batches also leave at least 4 tasks per worker thread (2 threads)
    assert sw.MIN_TASKS_PER_THREAD == 4
    capped = [len(b) for b in sw.batches(s.runs, max_runs=len(stops) // (4 * 2))]
    assert capped == [6] * 6 + [4, 1, 1, 1, 3, 3, 1]
    assert result.done == len(stops) and len(keys) == len(capped)
    rows = read_csv_table(tmp_path / "out" / sw.TABLE_CSV)
    assert [float(r["rms_a_b"]) for r in rows] == [r.scenario.vehicle.B0 for r in s.runs]
    assert [r["key"] for r in rows] == [r.key for r in s.runs]


# ----------------------------------------------------------------------- FMU reuse
def test_reused_fmu_instances_give_bit_identical_runs():
    from vrcosim.apps.sweep.units import UnitPool
    from vrcosim.fmu_cache import fmu_paths
    from vrcosim.apps.run import run_master

    paths = fmu_paths()
    cases = [load_scenario("paper", ["simulation.stop_time=0.1", "vehicle.B0=0.004"]),
             load_scenario("paper", ["simulation.stop_time=0.1", "vehicle.roughness=iso8608",
                                     "vehicle.seed=7", "vehicle.road_class=D"]),
             load_scenario("paper", ["simulation.stop_time=0.1", "vehicle.x0=599.95"]),  # stops
             load_scenario("paper", ["simulation.stop_time=0.1", "vehicle.v=15.0",
                                     "pavement.E1=2.0e9"])]
    fresh = [run_master("jacobi", c, paths) for c in cases]
    assert fresh[2].stopped and not fresh[0].stopped
    pool = UnitPool()
    try:
        for c, ref in list(zip(cases, fresh)) * 2:   # each case after each other one
            got = run_master("jacobi", c, paths, make_unit=pool.make)
            assert got.stopped == ref.stopped
            np.testing.assert_array_equal(got.data[:len(got)], ref.data[:len(ref)])
        assert pool.created == 2 and pool.reused == 2 * (2 * len(cases) - 1)
    finally:
        pool.close()


# ----------------------------------------------------------------------- stability cache
def test_stability_key_leaves_out_only_what_the_limit_does_not_depend_on():
    from vrcosim.analysis.modes import stability_limit
    from vrcosim.fmus.linear import coupled_linear

    base = load_scenario("paper", ["simulation.stop_time=0.2"])
    variants = ["vehicle.B0=0.05", "vehicle.L0=7.0", "vehicle.roughness=iso8608",
                "vehicle.road_class=F", "vehicle.seed=99", "vehicle.v=25.0",
                "vehicle.tire_liftoff=true", "vehicle.static_load=true",
                "vehicle.dt=0.0005", "pavement.dt=0.0005"]
    ref = stability_limit(coupled_linear(base.vehicle, base.pavement))
    for v in variants:
        scen = load_scenario("paper", ["simulation.stop_time=0.2", "simulation.communication_step=0.001", v])
        assert sw.stability_key(scen) == sw.stability_key(base), v
        assert stability_limit(coupled_linear(scen.vehicle, scen.pavement)) == ref, v
    for v in ["vehicle.k_t=[1.0e6, 2.0e6, 1.0e6, 2.0e6]", "vehicle.x0=300.0", "pavement.E1=3.0e9",
              "vehicle.m_t=[150.0, 300.0, 150.0, 300.0]"]:
        scen = load_scenario("paper", ["simulation.stop_time=0.2", v])
        assert sw.stability_key(scen) != sw.stability_key(base), v
    # and a sweep still rejects a step above the limit, once per distinct configuration
    with pytest.raises(sw.SweepError, match="stability limit"):
        sw.parse_sweep({"sweep": {}, "set": {"vehicle.dt": 2 * ref, "pavement.dt": 2 * ref,
                                              "simulation.communication_step": 2 * ref,
                                              "simulation.stop_time": 1000 * 2 * ref},
                        "axes": {"vehicle.B0": [0.002, 0.003]}})


# ----------------------------------------------------------------------- replicates
MC = """
[sweep]
metrics = ["rms_a_b", "max_F"]
replicates = 4
transient = 0.05
[set]
"simulation.stop_time" = 0.3
"simulation.master" = "monolithic"
"vehicle.roughness" = "iso8608"
[axes]
"vehicle.v" = [8.0, 14.0]
"""
T_975_3 = 3.182446305284263   # Student t, 97.5 % quantile, 3 degrees of freedom (tables)


def test_replicate_seeds_are_deterministic_distinct_and_key_free(tmp_path):
    f = write(tmp_path / "mc.toml", MC)
    s = sw.load_sweep(f)
    seeds = [r.params[sw.SEED_AXIS] for r in s.runs]
    assert len(s.runs) == 8 and len(set(seeds)) == 8
    # inside the one seed range of every master and FMI version (a 32-bit FMI Integer)
    assert all(isinstance(x, int) and 0 <= x <= 2 ** 31 - 1 for x in seeds)
    assert all(r.scenario.vehicle.seed == r.params[sw.SEED_AXIS] for r in s.runs)
    assert [r.params[sw.REPLICATE] for r in s.runs] == [0, 1, 2, 3] * 2
    assert len({r.cell for r in s.runs}) == 2
    # another process (other hash randomization) draws the same seeds
    code = ("import json, sys; from vrcosim.apps import sweep as sw; "
            f"print(json.dumps([r.params['vehicle.seed'] for r in sw.load_sweep({str(f)!r}).runs]))")
    other = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True,
                           env=dict(os.environ, PYTHONHASHSEED="12345"), check=True)
    assert json.loads(other.stdout) == seeds
    # the seeds depend on the scenario, not on the metric settings
    changed = sw.load_sweep(write(tmp_path / "mc2.toml", MC.replace("transient = 0.05", "transient = 0.1")))
    assert [r.params[sw.SEED_AXIS] for r in changed.runs] == seeds
    assert not {r.key for r in changed.runs} & {r.key for r in s.runs}
    # a seed given with replicates, or replicates on the sinusoidal road, are errors
    with pytest.raises(sw.SweepError, match="vehicle.seed"):
        sw.parse_sweep({"sweep": {"replicates": 2}, "set": {"vehicle.roughness": "iso8608"},
                        "axes": {"vehicle.seed": [1, 2]}})
    with pytest.raises(sw.SweepError, match="iso8608"):
        sw.parse_sweep({"sweep": {"replicates": 2}, "axes": {"vehicle.v": [8.0]}})


def test_replicate_statistics_equal_numpy(tmp_path, client, capsys):
    f = write(tmp_path / "mc.toml", MC)
    s = sw.load_sweep(f)
    out = tmp_path / "out"
    result = sw.run_sweep(s, out, client=client, progress=False, plot=True)
    # a replicate whose road lifts a tire off is done with a warning (and counts)
    assert result.done + result.warned == 8 and (out / sw.PLOT).is_file()
    rows = read_csv_table(out / sw.TABLE_CSV)
    assert [int(r["replicate"]) for r in rows] == [0, 1, 2, 3] * 2
    summary = {float(r["vehicle.v"]): r for r in read_csv_table(out / sw.SUMMARY_CSV)}
    cells = {c["vehicle.v"]: c for c in json.loads((out / sw.TABLE_JSON).read_text())["cells"]}
    assert set(summary) == set(cells) == {8.0, 14.0}
    for v in (8.0, 14.0):
        mine = [r for r in s.runs if r.params["vehicle.v"] == v]
        # the metrics recomputed here, from independent single runs of the same roads
        values = {"rms_a_b": [], "max_F": []}
        for run in mine:
            scen = load_scenario("paper", ["simulation.stop_time=0.3", "simulation.master=monolithic",
                                           "vehicle.roughness=iso8608", f"vehicle.v={v!r}",
                                           f"vehicle.seed={run.params['vehicle.seed']}"])
            rec = simulate(scen)
            keep = rec["time"] >= 0.05 - 1e-12
            values["rms_a_b"].append(rms_after(rec, 0.05))
            values["max_F"].append(max(float(np.abs(rec[f"vehicle.F[{i}]"][keep]).max()) for i in range(1, 5)))
        for m, x in values.items():
            x = np.array(x)
            mean, std = x.mean(), x.std(ddof=1)
            half = T_975_3 * std / math.sqrt(4)
            assert std > 0   # the replicates do draw different roads
            for table in (summary[v], cells[v]):
                assert float(table["n"]) == 4
                assert float(table[f"{m}_mean"]) == pytest.approx(mean, rel=1e-12)
                assert float(table[f"{m}_std"]) == pytest.approx(std, rel=1e-9)
                assert float(table[f"{m}_ci95_low"]) == pytest.approx(mean - half, rel=1e-9)
                assert float(table[f"{m}_ci95_high"]) == pytest.approx(mean + half, rel=1e-9)
    assert sw.main([str(f), "--out", str(out), "--summary"]) == 0
    text = capsys.readouterr().out
    assert (f"8 runs: {result.done} done, {result.warned} warned, 0 stopped, 0 failed, "
            f"0 not run") in text
    assert f"{float(summary[8.0]['rms_a_b_mean']):.6g}" in text
    # on demand export rebuilds the same files from the database
    before = {n: (out / n).read_text() for n in (sw.TABLE_CSV, sw.SUMMARY_CSV)}
    for n in before:
        (out / n).unlink()
    assert sw.main([str(f), "--out", str(out), "--export"]) == 0
    assert {n: (out / n).read_text() for n in before} == before


def seeded_run(scenario, metrics, transient, keep_series, fmu_key, code, reuse_units):
    """A stand-in whose metric is a known function of the seed and the speed; seed 3 fails."""
    seed, v = scenario.vehicle.seed, scenario.vehicle.v
    if seed == 3:
        return {"status": "failed", "metrics": {}, "error": "stand-in failure", "wall_time_s": 0.0}
    return {"status": "done", "metrics": {m: v + 0.1 * seed ** 2 for m in metrics}, "error": "",
            "wall_time_s": 0.0}


def test_seed_axis_statistics_skip_failed_runs(tmp_path, client):
    seeds = [1, 2, 3, 4, 5, 6]
    s = sw.parse_sweep({"sweep": {"metrics": ["rms_a_b"]},
                        "set": {"simulation.stop_time": 0.2, "simulation.master": "monolithic",
                                "vehicle.roughness": "iso8608"},
                        "axes": {"vehicle.v": [8.0, 12.0], "vehicle.seed": seeds}})
    assert s.statistic_axis == "vehicle.seed" and s.cell_axes == ["vehicle.v"]
    result = sw.run_sweep(s, tmp_path / "out", client=client, progress=False, plot=True,
                          run_function=seeded_run)
    assert (result.done, result.failed) == (10, 2)
    cells = {float(r["vehicle.v"]): r for r in read_csv_table(tmp_path / "out" / sw.SUMMARY_CSV)}
    t_975_4 = 2.7764451051977987   # Student t, 97.5 % quantile, 4 degrees of freedom (tables)
    for v in (8.0, 12.0):
        x = np.array([v + 0.1 * k ** 2 for k in seeds if k != 3])
        row = cells[v]
        assert (int(row["n"]), int(row["n_failed"]), int(row["n_missing"])) == (5, 1, 0)
        assert float(row["rms_a_b_mean"]) == pytest.approx(x.mean(), rel=1e-14)
        assert float(row["rms_a_b_std"]) == pytest.approx(x.std(ddof=1), rel=1e-12)
        half = t_975_4 * x.std(ddof=1) / math.sqrt(5)
        assert float(row["rms_a_b_ci95_low"]) == pytest.approx(x.mean() - half, rel=1e-12)
        assert float(row["rms_a_b_ci95_high"]) == pytest.approx(x.mean() + half, rel=1e-12)
    # a seed axis on the sinusoidal road is an error (the seed would change nothing)
    with pytest.raises(sw.SweepError, match="iso8608"):
        sw.parse_sweep({"sweep": {}, "axes": {"vehicle.seed": [1, 2]}})
