"""benchmarks/bench_speed.py runs, and its helpers do what they say (no timing asserted)."""
from __future__ import annotations

import importlib.util
import os
import re
import sys
from pathlib import Path

import pytest

from vrcosim.fmus import interface

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def bench():
    saved = os.environ.get("OPENBLAS_NUM_THREADS")
    spec = importlib.util.spec_from_file_location("bench_speed", ROOT / "benchmarks" / "bench_speed.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["bench_speed"] = module        # dataclasses look the module up by name
    try:
        spec.loader.exec_module(module)
    finally:                                    # the module sets it for its own process
        if saved is None:
            os.environ.pop("OPENBLAS_NUM_THREADS", None)
        else:
            os.environ["OPENBLAS_NUM_THREADS"] = saved
    yield module
    sys.modules.pop("bench_speed", None)


def test_smallest_configuration_runs(bench, fmu_paths, tmp_path, capsys):
    out = tmp_path / "speed.md"
    text = bench.main(["--quick", "--seconds", "0.02", "--repeat", "1", "--sizes", "10x10",
                       "100x30", "--out", str(out)],
                      fmu_paths=fmu_paths)
    assert out.read_text() == text + "\n"
    assert text in capsys.readouterr().out
    for heading in ("### Default scenario and coupling sizes", "### FMI floor", "### Targets"):
        assert heading in text
    for row in ("| default | 10x10 full | monolithic (bare step) |", "| default | 10x10 full | jacobi |",
                "| coupling | 100x30 self | monolithic (run loop) |", "| fmpy getReal/setReal |",
                "| preallocated ctypes |"):
        assert row in text
    # every row of the main table has a number in each timing cell
    for line in text.splitlines():
        if re.match(r"\| (default|coupling) \| ", line):
            cells = [c.strip() for c in line.strip("|").split("|")]
            assert all(re.fullmatch(r"\d+(\.\d)?", c) for c in cells[3:7]), line
    if bench.libcosim_available() is None:
        lib = [line for line in text.splitlines() if "| libcosim (simulate_until) |" in line]
        assert len(lib) == 1
        # libcosim and our jacobi-lagged end in the same state (exactly, in test_ssp)
        assert float(lib[0].strip("|").split("|")[-1]) <= 1e-9


def test_markdown_table(bench):
    text = bench.markdown_table(["a", "b"], [[1, "x|y"], ["", 2.5]])
    assert text.splitlines() == ["| a | b |", "|---|---|", "| 1 | x\\|y |", "|  | 2.5 |"]
    with pytest.raises(ValueError, match=r"rows\[1\] has 1 cells, headers 2"):
        bench.markdown_table(["a", "b"], [[1, 2], [3]])


def test_formatting(bench):
    assert bench.fmt_us(None) == "-"
    assert bench.fmt_us(12.345) == "12.3"
    assert bench.fmt_us(999.94) == "999.9"
    assert bench.fmt_us(7066.4) == "7066"
    assert bench.fmt_ratio(1 / 3) == "0.33"


def test_machine_description_from_cpuinfo(bench):
    cpuinfo = ("processor\t: 0\nmodel name\t: Test CPU 9000\nflags\t\t: fpu sse2 avx2 fma\n\n"
               "processor\t: 1\nmodel name\t: Other\nflags\t\t: avx512f\n")
    desc = bench.machine_description(cpuinfo)
    assert desc["CPU"] == "Test CPU 9000"               # the first processor's
    assert desc["ISA flags"] == "avx2+ fma+ avx512f-"
    assert desc["cores (os.cpu_count)"] == str(os.cpu_count())
    assert desc["Python"] == ".".join(map(str, sys.version_info[:3]))
    import numpy as np
    assert desc["numpy"] == np.__version__
    assert desc["kernel (VRCOSIM_KERNEL=c)"].split(":")[0] in ("c", "numpy", "not loaded")
    md = bench.machine_markdown({"CPU": "X", "Python": "3"})
    assert md == "- CPU: X\n- Python: 3"
    assert bench.machine_description("")["CPU"] == "unknown"


def test_machine_description_restores_the_kernel_switch(bench, monkeypatch):
    monkeypatch.setenv("VRCOSIM_KERNEL", "numpy")
    bench.machine_description("")
    assert os.environ["VRCOSIM_KERNEL"] == "numpy"
    monkeypatch.delenv("VRCOSIM_KERNEL")
    bench.machine_description("")
    assert "VRCOSIM_KERNEL" not in os.environ


def test_step_clock(bench, monkeypatch):
    ticks = iter([(1.0, 10.0), (1.5, 11.0), (3.0, 14.0)])
    clock = bench.StepClock()
    now = {}

    def advance():
        now["cpu"], now["wall"] = next(ticks)

    monkeypatch.setattr(bench.time, "process_time", lambda: now["cpu"])
    monkeypatch.setattr(bench.time, "perf_counter", lambda: now["wall"])
    for done in (1, 2, 3):
        advance()
        clock(done, 3)
    # steps 2 and 3 are timed: (3.0 - 1.0) / 2 s CPU, (14 - 10) / 2 s wall
    assert clock.us_per_step() == (1e6, 2e6)
    short = bench.StepClock()
    with pytest.raises(RuntimeError, match="too few steps"):
        short.us_per_step()


def test_samples(bench):
    s = bench.Samples()
    for cpu in (3.0, 1.0, 2.0, 10.0):
        s.add(cpu, cpu + 1)
    assert s.min == 1.0 and s.median == 2.5 and s.wall == [4.0, 2.0, 3.0, 11.0]


def test_kernel_note(bench):
    assert bench.kernel_note({"kernel": {"pavement": "c", "vehicle": "numpy",
                                         "report": "c: avx2 ..."}}) == "pavement=c vehicle=numpy"
    info = {"fmus": {"vehicle": {"kernel": "unknown: not loaded"},
                     "pavement": {"kernel": "c: prebuilt avx2 (shipped in the FMU): x"}}}
    assert bench.kernel_note(info) == "vehicle=unknown pavement=c"
    assert bench.kernel_note({}) == ""


def test_run_blocks_interleaves_and_alternates(bench):
    calls = []

    def job(key, value):
        def run():
            calls.append(key)
            return value, value + 0.5, f"note {key[3]}"
        return bench.Job(key, run)

    a_n, a_k = ("s", "a", "p", "numpy"), ("s", "a", "p", "kernel")
    b_ = ("s", "b", "p", "-")
    res = bench.run_blocks([job(a_n, 1.0), job(a_k, 2.0), job(b_, 3.0)], 3,
                           log=lambda *a, **k: None)
    assert calls == [a_n, a_k, b_, a_k, a_n, b_, a_n, a_k, b_]
    assert res[a_k].cpu == [2.0] * 3 and res[a_k].wall == [2.5] * 3
    assert res[a_k].note == "note kernel"            # recorded once, not per block


def _samples(bench, value):
    s = bench.Samples()
    s.add(value, value)
    return s


def test_targets(bench):
    res = {("default", "10x10 full", "jacobi", "kernel"): _samples(bench, 40.0),
           ("default", "10x10 full", "monolithic (bare step)", "kernel"): _samples(bench, 25.0),
           ("default", "10x10 full", "monolithic (run loop)", "kernel"): _samples(bench, 10.0),
           ("coupling", "10x10 full", "monolithic (run loop)", "numpy"): _samples(bench, 90.0),
           ("coupling", "10x10 full", "monolithic (run loop)", "kernel"): _samples(bench, 100.0),
           ("libcosim", "10x10 full", "libcosim", "kernel"): _samples(bench, 100.0),
           ("libcosim", "10x10 full", "our jacobi-lagged", "kernel"): _samples(bench, 45.0)}
    rows = {text: (measured, met) for text, measured, met in bench.targets(res)}
    assert rows["FMU jacobi ≤ 50 µs/step (≥ 20× real time), kernel"] == ("40.0 µs/step", "yes")
    assert rows["monolithic ≤ 20 µs/step (≥ 50× real time), bare step, kernel"] == \
        ("25.0 µs/step", "**no**")
    assert rows["FMU jacobi / monolithic (run loop) ≤ 3, kernel"] == ("4.00×", "**no**")
    assert rows["FMU jacobi / monolithic (bare step) ≤ 3, kernel"] == ("1.60×", "yes")
    assert rows['"full" 10x10: kernel not slower than numpy (numpy/kernel ≥ 1)'] == \
        ("0.90×", "**no**")
    assert rows['"full" 20x20: kernel not slower than numpy (numpy/kernel ≥ 1)'] == \
        ("not measured", "-")
    assert rows['"self" 100x30 monolithic ≤ 30 µs/step, kernel'] == ("not measured", "-")
    assert rows["libcosim / our jacobi-lagged (libcosim's algorithm) ≥ 2 (same FMUs, kernel)"] \
        == ("2.22×", "yes")
    assert rows["libcosim / our jacobi (the default) ≥ 2 (same FMUs, kernel)"] == ("2.50×", "yes")


def test_max_rel_difference(bench):
    recorder = {"a": [0.0, -4.0, 2.0], "b": [0.0, 0.0, 0.0]}
    assert bench.max_rel_difference({"a": 2.0, "b": 0.0}, recorder) == 0.0
    # |3 - 2| / max|a| = 1/4; b is all zero: absolute
    assert bench.max_rel_difference({"a": 3.0, "b": 1e-3}, recorder) == 0.25
    assert bench.max_rel_difference({"a": 2.0, "b": 0.5}, recorder) == 0.5


def test_fmu_masters(bench):
    from vrcosim.cosim.masters import MASTERS

    names = bench.fmu_masters()
    assert names[:2] == ["jacobi", "jacobi-lagged"]
    assert not {"gauss-seidel", "iterative", "monolithic"} & set(names)
    assert set(names) <= set(MASTERS)


def test_noop_pair_has_the_interface_ports(bench, tmp_path):
    from fmpy import read_model_description

    paths = bench.build_noop_pair(tmp_path, interface.DEFAULT_LOADS)
    md = {role: {v.name: v.causality for v in read_model_description(str(p)).modelVariables}
          for role, p in paths.items()}
    # every connection of our system exists, output -> input
    for (src, src_var), (dst, dst_var) in interface.CONNECTIONS:
        assert md[src][src_var] == "output", (src, src_var)
        assert md[dst][dst_var] == "input", (dst, dst_var)
    assert len(interface.CONNECTIONS) == 6 * interface.DEFAULT_LOADS
    with pytest.raises(ValueError, match="n = 0"):
        bench.build_noop_pair(tmp_path / "x", 0)


def test_floor_pair_transfers_in_dependency_order(bench, tmp_path):
    pair = bench.FloorPair(bench.build_noop_pair(tmp_path, 2), 2)
    try:
        veh, pav = pair.units["vehicle"], pair.units["pavement"]
        src, dst = pair.refs["geometry"]
        assert len(src) == len(dst) == 6          # x, y, vx of 2 wheels
        assert [len(pair.refs[k][0]) for k in ("deflection", "force")] == [4, 2]
        for lean in (False, True):
            pav.setReal(dst, [0.0] * 6)                 # every input back to 0

            veh.setReal(pair.refs["deflection"][1], [0.0] * 4)
            pav.setReal(pair.refs["force"][1], [0.0] * 2)
            cpu, wall = pair.run(3, lean)
            assert cpu >= 0.0 and wall > 0.0
            for k in ("geometry", "deflection", "force"):
                s, d = pair.refs[k]
                a, b = (veh, pav) if k != "deflection" else (pav, veh)
                got = b.getReal(d)
                assert got == a.getReal(s) and all(v >= 100.0 for v in got), (lean, k, got)
        assert pair.t == pytest.approx(6e-3)
    finally:
        pair.close()
