"""FMI 3.0 builds of both units (pythonfmu3): validation, the contract of the interface table,
bit-identity with the FMI 2.0 FMUs alone and in co-simulation, FMU state, return statuses.

References are independent of the code under test: the FMI 2.0 FMUs (another exporter,
another FMI API in fmpy), fmpy's validator, the parameter dataclasses' defaults, and SI
unit exponents written out here.
"""
from __future__ import annotations

import dataclasses
import json
import math
import shutil
import zipfile

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave
from fmpy.fmi3 import FMU3Slave
from fmpy.validation import validate_fmu

from vrcosim.fmus import interface
from vrcosim.fmus.pavement.model import PavementParams
from vrcosim.fmus.vehicle.model import VehicleParams
from vrcosim.apps.cli import main
from vrcosim.apps.run import run_master

from vrcosim.scenario import load_scenario

NAMES = ("Vehicle", "Pavement")
DISCARD, ERROR, FATAL = 2, 3, 4
TYPE3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}


@pytest.fixture(scope="module")
def fmu3(tmp_path_factory):
    """``vrcosim build-fmus --fmi 3 --out DIR``; ``{name: Path}``."""
    out = tmp_path_factory.mktemp("fmi3")
    assert main(["build-fmus", "--backend", "python", "--fmi", "3", "--out", str(out)]) == 0
    return {name: out / f"{name}.fmu" for name in NAMES}


class Host3:
    """One FMI 3.0 instance through fmpy's FMU3Slave; ``log`` holds (status, category, text)."""

    def __init__(self, path, name="inst"):
        self.md = read_model_description(str(path))
        self.dir = extract(str(path))
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.kind = {v.name: v.type for v in self.md.modelVariables}
        self.log: list = []
        self.fmu = FMU3Slave(guid=self.md.guid, unzipDirectory=self.dir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=name)
        self.fmu.instantiate(loggingOn=True, logMessage=self._logger)
        self.time = 0.0
        self.alive = True

    def _logger(self, env, status, category, message):
        self.log.append((int(status), category.decode() if category else "", message.decode()))

    def start(self, params=None):
        self.fmu.enterInitializationMode(startTime=0.0)
        self.set(params or {})
        self.fmu.exitInitializationMode()
        return self

    def set(self, values):
        for name, value in values.items():
            kind = self.kind[name]
            getattr(self.fmu, f"set{kind}")([self.vr[name]], [value])

    def get(self, names):
        return np.array(self.fmu.getFloat64([self.vr[n] for n in names]))

    def step(self, h, n=1):
        for _ in range(n):
            self.fmu.doStep(self.time, h)
            self.time += h

    def summaries(self):
        return [m for _, c, m in self.log if c == "vrcosimError"]

    def messages(self, status):
        return [m for s, _, m in self.log if s == status]

    def close(self):
        if self.alive:
            try:
                self.fmu.terminate()
            except FMICallException:     # after fmi3Error: already Terminated
                pass
            self.fmu.freeInstance()
            self.alive = False
        shutil.rmtree(self.dir, ignore_errors=True)


def _bits(values) -> bytes:
    return np.ascontiguousarray(values, dtype=np.float64).tobytes()


# ------------------------------------------------------------------ build and modelDescription
@pytest.mark.parametrize("name", NAMES)
def test_fmi3_build_validates_clean(fmu3, name):
    assert validate_fmu(str(fmu3[name])) == []
    md = read_model_description(str(fmu3[name]))
    assert md.fmiVersion == "3.0" and md.coSimulation is not None
    assert md.generationTool.startswith("PythonFMU3")
    cs = md.coSimulation
    assert cs.canGetAndSetFMUstate and cs.canSerializeFMUstate      # fmpy spells them so
    assert cs.canHandleVariableCommunicationStepSize and not cs.needsExecutionTool
    with zipfile.ZipFile(fmu3[name]) as z:
        files = z.namelist()
    assert f"binaries/x86_64-linux/{name}.so" in files
    # the bundled model package is named after the instantiation token
    package = "vrcosim_fmus_" + md.guid.replace("-", "")
    assert any(f.startswith(f"resources/{package}/") for f in files)
    assert md.author == "vrcosim" and md.description


@pytest.mark.parametrize("name, table", [("Vehicle", interface.VEHICLE),
                                         ("Pavement", interface.PAVEMENT)])
def test_variables_units_and_dependencies_follow_the_interface_table(fmu3, fmu_paths, name, table):
    md3 = read_model_description(str(fmu3[name]))
    md2 = read_model_description(str(fmu_paths[name]))
    v3 = {v.name: v for v in md3.modelVariables}
    # the same scalar variables as the FMI 2.0 FMU, plus FMI 3.0's independent variable
    assert [v.name for v in md3.modelVariables] == [v.name for v in md2.modelVariables] + ["time"]
    for v2 in md2.modelVariables:
        v = v3[v2.name]
        assert (v.causality, v.variability, v.type) == (v2.causality, v2.variability,
                                                        TYPE3[v2.type]), v2.name
    assert (v3["time"].causality, v3["time"].unit) == ("independent", "s")
    for var in table:
        if var.kind == "Real":
            assert v3[var.name].unit == var.unit, var.name
    # SI exponents of a few units, written out here
    units = {u.name: u.baseUnit for u in md3.unitDefinitions}
    for unit, expected in {"N": dict(kg=1, m=1, s=-2), "m/s2": dict(m=1, s=-2),
                           "Pa": dict(kg=1, m=-1, s=-2), "N.s/m3": dict(kg=1, m=-2, s=-1)}.items():
        if unit in units:
            base = units[unit]
            assert {k: getattr(base, k) for k in ("kg", "m", "s", "A", "K", "mol", "cd", "rad")
                    if getattr(base, k)} == expected, unit
    # per-wheel dependencies, as declared in the table (FMI 3.0: by value reference)
    outputs = {u.variable.name: u for u in md3.outputs}
    assert list(outputs) == [u.variable.name for u in md2.outputs]
    for var in interface.outputs(table):
        assert sorted(d.name for d in outputs[var.name].dependencies) == sorted(var.depends_on)
    initial = {u.variable.name: u.dependencies for u in md3.initialUnknowns}
    assert set(initial) == set(outputs) and all(d is None for d in initial.values())


@pytest.mark.parametrize("name, params_cls", [("Vehicle", VehicleParams),
                                              ("Pavement", PavementParams)])
def test_parameter_start_values_are_the_model_defaults(fmu3, name, params_cls):
    md = read_model_description(str(fmu3[name]))
    start = {v.name: v.start for v in md.modelVariables if v.causality == "parameter"}
    defaults = params_cls()
    for field in dataclasses.fields(params_cls):
        if getattr(defaults, field.name) is None:   # body_axles, hitch_x: articulated only
            continue
        value = getattr(defaults, field.name)
        values = value if isinstance(value, tuple) else (value,)
        names = ([interface.wheel(field.name, i) for i in interface.WHEELS]
                 if isinstance(value, tuple) else [field.name])
        for n, expected in zip(names, values):
            got = start[n]
            if isinstance(expected, bool):
                assert str(got).lower() == str(expected).lower(), n
            elif isinstance(expected, float):
                assert float(got) == expected, n
            else:
                assert str(got) == str(expected), n


# ------------------------------------------------------------------ bit-identity with FMI 2.0
def test_vehicle_alone_equals_the_fmi2_vehicle_bit_for_bit(fmu3, fmu_paths):
    """w = wdot = 0 for 2 s, every output at every communication point, via fmpy directly."""
    md2 = read_model_description(str(fmu_paths["Vehicle"]))
    dir2 = extract(str(fmu_paths["Vehicle"]))
    fmu2 = FMU2Slave(guid=md2.guid, unzipDirectory=dir2,
                     modelIdentifier=md2.coSimulation.modelIdentifier, instanceName="v2")
    fmu2.instantiate()
    fmu2.setupExperiment(startTime=0.0)
    fmu2.enterInitializationMode()
    fmu2.exitInitializationMode()
    host3 = Host3(fmu3["Vehicle"], "v3").start()
    names = [v.name for v in interface.outputs(interface.VEHICLE)]
    vr2 = {v.name: v.valueReference for v in md2.modelVariables}
    refs2 = [vr2[n] for n in names]
    inputs = [v.name for v in interface.inputs(interface.VEHICLE)]
    h, n_steps = 1e-3, 2000
    try:
        fmu2.setReal([vr2[n] for n in inputs], [0.0] * len(inputs))
        host3.set({n: 0.0 for n in inputs})
        for n in range(n_steps + 1):
            a, b = fmu2.getReal(refs2), host3.get(names)
            assert _bits(a) == _bits(b), (n * h, np.array(a) - b)
            if n == n_steps:
                break
            fmu2.doStep(n * h, h)
            host3.fmu.doStep(n * h, h)
        assert np.abs(b).max() > 0                     # the truck did move on its road
    finally:
        fmu2.terminate()
        fmu2.freeInstance()
        shutil.rmtree(dir2, ignore_errors=True)
        host3.close()


def _columns_equal(run_a, run_b):
    for col in ["time"] + load_scenario("paper").system().columns():
        assert _bits(run_a[col]) == _bits(run_b[col]), col


def test_fmi3_cosimulation_equals_the_fmi2_one_bit_for_bit(fmu3, fmu_paths):
    """Both units FMI 3.0, jacobi, 1 s; and a mixed system (FMI 2.0 truck, FMI 3.0 road)."""
    scenario = load_scenario(None, ["simulation.stop_time=1.0"])
    run2 = run_master("jacobi", scenario, fmu_paths)
    run3 = run_master("jacobi", scenario, fmu3)
    mixed = run_master("jacobi", scenario, {"Vehicle": fmu_paths["Vehicle"],
                                            "Pavement": fmu3["Pavement"]})
    assert run2.stopped is None and run3.stopped is None and mixed.stopped is None
    assert len(run3) == 1001
    assert all(f["generation_tool"].startswith("PythonFMU3") for f in run3.info["fmus"].values())
    assert run3.info["exchange_order"] == run2.info["exchange_order"]
    _columns_equal(run2, run3)
    _columns_equal(run2, mixed)


def test_iterative_master_rolls_fmi3_units_back_like_fmi2_ones(fmu3, fmu_paths):
    scenario = load_scenario(None, ["simulation.stop_time=0.2", "simulation.hold='trapezoidal'"])
    run2 = run_master("iterative", scenario, fmu_paths)
    run3 = run_master("iterative", scenario, fmu3)
    assert run3.stopped is None and run3.info["trial_steps"]["max"] >= 1
    assert run3.info["trial_steps"] == run2.info["trial_steps"]
    _columns_equal(run2, run3)


# ------------------------------------------------------------------ FMU state
@pytest.mark.parametrize("name", NAMES)
def test_serialized_state_continues_bit_identically_in_a_new_instance(fmu3, name):
    table = interface.VEHICLE if name == "Vehicle" else interface.PAVEMENT
    outputs = [v.name for v in interface.outputs(table)]
    loads = {} if name == "Vehicle" else {**{f"F[{i}]": 2e4 for i in interface.WHEELS},
                                          **{f"x[{i}]": 20.0 + i for i in interface.WHEELS},
                                          **{f"vx[{i}]": 20.0 for i in interface.WHEELS}}
    h = 1e-3
    first = Host3(fmu3[name], "a").start()
    try:
        first.set(loads)
        first.step(h, 300)
        state = first.fmu.getFMUState()
        blob = first.fmu.serializeFMUState(state)
        first.fmu.freeFMUState(state)
        saved = json.loads(blob.decode("utf-8"))          # JSON, not pickle
        assert json.dumps(saved).count("vrcosim-fmu-state/1") == 1
        ahead = []
        for _ in range(200):
            first.step(h)
            ahead.append(first.get(outputs))
    finally:
        first.close()
    second = Host3(fmu3[name], "b").start()
    try:
        state = second.fmu.deserializeFMUState(blob)
        second.fmu.setFMUState(state)
        second.fmu.freeFMUState(state)
        second.time = 0.3
        for expected in ahead:
            second.step(h)
            assert _bits(second.get(outputs)) == _bits(expected)
    finally:
        second.close()


# ------------------------------------------------------------------ statuses
def test_off_plate_is_fmi3_discard_at_the_last_good_point(fmu3):
    host = Host3(fmu3["Pavement"], "pavement").start()
    outs = [v.name for v in interface.outputs(interface.PAVEMENT)]
    try:
        host.set({**{f"F[{i}]": 1e4 for i in interface.WHEELS}, "x[2]": 100.0})
        host.step(1e-3, 5)
        before = host.get(outs)
        host.set({"x[2]": -0.5})
        with pytest.raises(FMICallException) as info:
            host.fmu.doStep(host.time, 1e-3)
        assert (info.value.function, info.value.status) == ("fmi3DoStep", DISCARD)
        msg = host.messages(DISCARD)[-1]
        assert "tire 2 is off the plate" in msg and "(-0.5, 12.0) m" in msg, msg
        assert host.summaries() == []
        host.set({"x[2]": 100.0})                # fmi3Discard: still in Step Mode
        assert _bits(host.get(outs)) == _bits(before)         # the step was not taken
        host.step(1e-3)
    finally:
        host.close()


@pytest.mark.parametrize("var, value", [("w[2]", math.nan), ("wdot[4]", -math.inf)])
def test_non_finite_input_is_fmi3_error(fmu3, var, value):
    host = Host3(fmu3["Vehicle"], "vehicle").start()
    try:
        host.step(1e-3, 2)
        host.set({var: value})
        with pytest.raises(FMICallException) as info:
            host.fmu.doStep(host.time, 1e-3)
        assert (info.value.function, info.value.status) == ("fmi3DoStep", ERROR)
        assert f"input {var} is not finite: {value!r}" in host.messages(ERROR)[-2]
        assert host.summaries() == [f"[vehicle] vehicle FMU: fmi3DoStep failed: input `{var}` is not "
                                    f"finite: {value!r}"]
        assert host.messages(FATAL) == []
    finally:
        host.close()


def test_step_not_a_multiple_of_dt_is_fmi3_error(fmu3):
    host = Host3(fmu3["Pavement"], "pavement").start()
    try:
        with pytest.raises(FMICallException) as info:
            host.fmu.doStep(0.0, 1.5e-3)
        assert info.value.status == ERROR
        assert "communication step 0.0015 s" in host.messages(ERROR)[0]
    finally:
        host.close()


def test_invalid_parameters_are_fmi3_error_and_the_instance_can_be_freed(fmu3):
    """pythonfmu3 turns an exception outside doStep into fmi3Fatal; the FMI 3.0 shim makes
    the marked one fmi3Error and hands each message to the host after the call."""
    host = Host3(fmu3["Vehicle"], "vehicle")
    try:
        host.fmu.enterInitializationMode(startTime=0.0)
        host.set({"m_b": -1.0, "k_t[2]": math.inf})
        with pytest.raises(FMICallException) as info:
            host.fmu.exitInitializationMode()
        assert (info.value.function, info.value.status) == ("fmi3ExitInitializationMode", ERROR)
        errors = host.messages(ERROR)
        assert "[vehicle] invalid vehicle parameter m_b = -1.0: must be positive" in errors
        assert "[vehicle] invalid vehicle parameter k_t[2] = inf: must be finite" in errors
        summary, = host.summaries()
        assert summary.startswith("[vehicle] vehicle FMU: fmi3ExitInitializationMode failed: "
                                  "2 invalid vehicle parameter(s)"), summary
        assert host.messages(FATAL) == []          # pythonfmu3's contentless line is gone
    finally:
        host.close()              # terminate and free after Fatal: no crash
    again = Host3(fmu3["Vehicle"], "vehicle2").start()   # a new instance in the same process
    try:
        again.step(1e-3, 2)
        assert np.isfinite(again.get(["z_b"])).all()
    finally:
        again.close()


def test_parameter_set_after_initialization_is_refused(fmu3):
    host = Host3(fmu3["Vehicle"], "vehicle").start()
    try:
        host.step(1e-3)
        with pytest.raises(FMICallException) as info:
            host.set({"v": 20.0})
        assert (info.value.function, info.value.status) == ("fmi3SetFloat64", ERROR)
        assert host.messages(ERROR)[-2] == ("[vehicle] parameter v is fixed after "
                                            "initialization; refusing to set it to 20.0")
        assert host.summaries() == ["[vehicle] vehicle FMU: fmi3SetFloat64 failed: parameter v "
                                    "set after initialization"]
        assert host.messages(FATAL) == []
    finally:
        host.close()


# ------------------------------------------------------------------ cache
def test_fmi3_build_is_cached():
    """In the session's cache (tests/conftest.py): built here or by an earlier test, then
    not built again."""
    from vrcosim.fmu_cache import cache_root, fmu3_paths

    paths = fmu3_paths()
    stamps = {n: p.stat().st_mtime_ns for n, p in paths.items()}
    assert fmu3_paths() == paths
    assert {n: p.stat().st_mtime_ns for n, p in paths.items()} == stamps   # not rebuilt
    assert all(read_model_description(str(p)).fmiVersion == "3.0" for p in paths.values())
    assert paths["Vehicle"].parent.parent == cache_root()
    assert paths["Vehicle"].parent.name.startswith("fmi3-")      # apart from the FMI 2.0 build


def test_start_time_is_dropped_by_pythonfmu3_so_the_fmus_start_at_zero(fmu3):
    """fmi3EnterInitializationMode's startTime never reaches Python (pythonfmu3 0.3.4)."""
    host = Host3(fmu3["Vehicle"], "vehicle")
    try:
        host.fmu.enterInitializationMode(startTime=5.0)
        host.fmu.exitInitializationMode()
        saved = host.fmu.getFMUState()
        with pytest.raises(FMICallException) as info:
            host.fmu.doStep(5.0, 1e-3)
        assert info.value.status == ERROR
        assert "communication point 5.0 s does not match the vehicle FMU's time 0.0 s" \
            in host.messages(ERROR)[0]
        host.fmu.setFMUState(saved)              # out of Terminated (where the Error led)
        host.fmu.doStep(0.0, 1e-3)               # the FMU's own time still steps
        host.fmu.freeFMUState(saved)
    finally:
        host.close()


def test_foreign_state_is_refused(fmu3):
    road = Host3(fmu3["Pavement"], "pavement").start()
    truck = Host3(fmu3["Vehicle"], "vehicle").start()
    try:
        state = road.fmu.getFMUState()
        own = truck.fmu.getFMUState()
        with pytest.raises(FMICallException) as info:
            truck.fmu.setFMUState(state)
        assert (info.value.function, info.value.status) == ("fmi3SetFMUState", ERROR)
        assert "not a vehicle state of format vrcosim-fmu-state/1" in truck.messages(ERROR)[0]
        road.fmu.freeFMUState(state)
        with pytest.raises(FMICallException):   # FMI 3.0: an fmi3Error leads to Terminated
            truck.step(1e-3)
        assert truck.messages(ERROR)[-2].startswith("[vehicle] fmi3DoStep is not allowed in "
                                                    "state Terminated (entered when "
                                                    "fmi3SetFMUState failed: ")
        truck.fmu.setFMUState(own)               # its own state: it goes on unchanged
        truck.time = 0.0
        truck.step(1e-3)
        truck.fmu.freeFMUState(own)
    finally:
        road.close()
        truck.close()


def test_each_fmi3_build_runs_its_own_bundled_code(fmu3, tmp_path):
    """Two FMI 3.0 builds of the Vehicle side by side in a process that has `fmus` imported."""
    import gc

    from vrcosim.fmus.build3 import build_fmu3
    from vrcosim.fmus.vehicle.model import VehicleParams
    from vrcosim.fmus.units.vehicle import VehicleUnit

    other = build_fmu3("Vehicle", tmp_path)
    hosts = [Host3(fmu3["Vehicle"], "a").start(), Host3(other, "b").start()]
    outputs = [v.name for v in interface.outputs(interface.VEHICLE)]
    reference = VehicleUnit(VehicleParams())         # the package imported here
    for _ in range(30):
        reference.do_step(1e-3)
    out = reference.outputs()
    expected = [float(out[n[:-1].split("[")[0]][int(n[-2]) - 1]) if "[" in n else float(out[n])
                for n in outputs]
    try:
        origins = [h.fmu.getString([h.vr["code_origin"]])[0] for h in hosts]
        tokens = [h.md.guid.replace("-", "") for h in hosts]
        assert tokens[0] != tokens[1]
        for origin, token in zip(origins, tokens):
            assert origin.startswith(f"vrcosim_fmus_{token}.units.vehicle ")
        for h in hosts:
            h.step(1e-3, 30)
            assert _bits(h.get(outputs)) == _bits(expected)
    finally:
        for h in hosts:
            h.close()
    for k in range(12):                              # repeated instantiation in one process
        host = Host3(fmu3["Pavement"], f"i{k}").start()
        host.step(1e-3)
        host.close()
    gc.collect()            # once: a full collection of a test worker's heap takes 0.3 s


FATAL_PATHS = r"""
import sys
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

def instance(path, name):
    md = read_model_description(path)
    fmu = FMU3Slave(guid=md.guid, unzipDirectory=extract(path),
                    modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
    fmu.instantiate(logMessage=lambda *args: None)
    fmu.enterInitializationMode()
    return fmu, {v.name: v.valueReference for v in md.modelVariables}

def fails(call):
    try:
        call()
    except Exception:
        return
    sys.exit("the call did not fail")

truck, vr = instance(sys.argv[1], "freed")
truck.exitInitializationMode()
for _ in range(3):
    fails(lambda: truck.setFloat64([vr["v"]], [20.0]))
truck.reset()
truck.enterInitializationMode()
truck.setFloat64([vr["m_b"]], [-1.0])
fails(truck.exitInitializationMode)
fails(truck.terminate)           # fmi3Error led to Terminated
truck.freeInstance()
kept, vr = instance(sys.argv[1], "never freed")
kept.exitInitializationMode()
fails(lambda: kept.setFloat64([vr["v"]], [20.0]))
print("done")
"""


def test_fatal_paths_leave_the_interpreter_intact(fmu3, tmp_path):
    """Fail, reset, fail, free, fail without freeing: a clean exit under the debug allocator.

    A reference count off by one after pythonfmu3's ``cleanPyObject`` crashed the host at
    exit (SIGSEGV in the final garbage collection) every time with ``PYTHONMALLOC=debug``.
    """
    import os
    import subprocess
    import sys

    script = tmp_path / "fatal_paths.py"
    script.write_text(FATAL_PATHS)
    env = {**os.environ, "PYTHONMALLOC": "debug"}
    run = subprocess.run([sys.executable, "-X", "dev", str(script), str(fmu3["Vehicle"])],
                         capture_output=True, text=True, timeout=120, env=env, cwd=tmp_path)
    assert run.returncode == 0, run.stderr[-2000:]
    assert run.stdout.strip() == "done"


# ------------------------------------------------------------------ compiled kernel
@pytest.mark.usefixtures("compiled_kernel")      # tests/conftest.py
def test_fmi3_pavement_ships_the_kernel_and_steps_like_the_fmi2_kernel(fmu3, fmu_paths,
                                                                       monkeypatch):
    """Pavement.fmu (FMI 3.0) carries the kernel library of every ISA variant and its
    record, like the FMI 2.0 one; with VRCOSIM_KERNEL=c its bundled code takes the prebuilt
    kernel and a jacobi run equals the FMI 2.0 kernel run bit for bit (the same library,
    the same products)."""
    from vrcosim.fmus import kernel

    with zipfile.ZipFile(fmu3["Pavement"]) as z:
        names = z.namelist()
        record_name = [n for n in names if n.endswith("kernel/pavement_kernel_linux64.txt")]
        assert len(record_name) == 1, names
        record = z.read(record_name[0]).decode()
        for isa in kernel.VARIANTS:
            library = [n for n in names if n.endswith(f"kernel/pavement_kernel_linux64_{isa}.so")]
            assert len(library) == 1 and z.read(library[0])[:4] == b"\x7fELF", isa
    assert record.startswith("on: ") and f"sha256={kernel.source_hash()}" in record
    scenario = load_scenario(None, ["simulation.stop_time=0.3"])
    monkeypatch.setenv(kernel.ENV, "numpy")
    plain = run_master("jacobi", scenario, fmu3)
    monkeypatch.setenv(kernel.ENV, "c")
    run2 = run_master("jacobi", scenario, fmu_paths)
    run3 = run_master("jacobi", scenario, fmu3)
    assert run2.info["fmus"]["pavement"]["kernel"].startswith("c: prebuilt")
    assert run3.info["fmus"]["pavement"]["kernel"].startswith("c: prebuilt")
    assert run3.stopped is None and len(run3) == 301
    _columns_equal(run2, run3)
    # the kernel did step the FMI 3.0 road: to rounding, not bit for bit, numpy's results
    w_c, w_numpy = np.asarray(run3["pavement.w[1]"]), np.asarray(plain["pavement.w[1]"])
    assert not np.array_equal(w_c, w_numpy)
    assert np.abs(w_c - w_numpy).max() <= 1e-10 * np.abs(w_numpy).max()


def test_fmi3_build_for_three_axles_has_six_wheels_and_six_loads(monkeypatch, tmp_path):
    """`fmu3_paths(axles=3)` (what `vrcosim build-fmus --fmi 3 --axles 3` builds): the
    Vehicle has the inputs of 6 wheels and its description says 3 axles, the Pavement 6
    loads (it silently built 2 axles before)."""
    from vrcosim.fmu_cache import fmu3_paths

    paths = fmu3_paths(axles=3)
    vehicle, pavement = (read_model_description(str(paths[n])) for n in ("Vehicle", "Pavement"))
    inputs = {v.name for v in vehicle.modelVariables if v.causality == "input"}
    assert inputs == {f"{q}[{i}]" for q in ("w", "wdot") for i in range(1, 7)}
    assert "3 axles" in vehicle.description
    loads = {v.name for v in pavement.modelVariables if v.causality == "input"}
    assert loads == {f"{q}[{i}]" for q in ("F", "x", "y", "vx") for i in range(1, 7)}
    axles = next(v for v in vehicle.modelVariables if v.name == "axles")
    assert axles.start == "3"


@pytest.mark.slow
def test_build_fmus_fmi3_axles_on_the_command_line(tmp_path):
    from vrcosim.apps.cli import main

    assert main(["build-fmus", "--fmi", "3", "--axles", "4", "--loads", "9",
                 "--out", str(tmp_path)]) == 0
    vehicle = read_model_description(str(tmp_path / "Vehicle.fmu"))
    pavement = read_model_description(str(tmp_path / "Pavement.fmu"))
    assert sum(v.causality == "input" for v in vehicle.modelVariables) == 2 * 8
    assert sum(v.causality == "input" for v in pavement.modelVariables) == 4 * 9


# ------------------------------------------------------------------ the FMI 3.0 shim
def test_the_shim_is_in_front_of_pythonfmu3(fmu3):
    from vrcosim.fmus.build import shim_status

    for name, path in fmu3.items():
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            shim = z.read(f"binaries/x86_64-linux/{name}.so")
            inner = z.read(f"binaries/x86_64-linux/{name}_pythonfmu.so")
        assert shim[:4] == inner[:4] == b"\x7fELF" and len(shim) < len(inner)
        assert b"finalizePythonInterpreter" in inner         # pythonfmu3's library
        assert shim_status(path).startswith("on: fmi3_shim.c"), shim_status(path)
        assert "resources/vrcosim_python.txt" in names


@pytest.mark.parametrize("call", ["enterInitializationMode", "exitInitializationMode"])
def test_initialization_calls_after_two_steps_are_fmi3_error(fmu3, call):
    """FMI 3.0, 2.3: fmi3EnterInitializationMode only in Instantiated, fmi3Exit... only in
    Initialization Mode; in Step Mode they return fmi3Error naming the call and the state
    (they re-initialized the unit with fmi3OK before)."""
    host = Host3(fmu3["Vehicle"], "vehicle").start()
    try:
        host.step(1e-3, 2)
        before = host.get(["z_b", "x[1]"])
        with pytest.raises(FMICallException) as info:
            getattr(host.fmu, call)()
        name = f"fmi3{call[0].upper()}{call[1:]}"
        assert (info.value.function, info.value.status) == (name, ERROR)
        allowed = "InitializationMode" if call.startswith("exit") else "Instantiated"
        assert f"[vehicle] {name} is not allowed in state StepMode; FMI 3.0 allows it only in " \
               f"{allowed}" in host.messages(ERROR)
        assert _bits(host.get(["z_b", "x[1]"])) == _bits(before)   # getters: Terminated
        with pytest.raises(FMICallException):
            host.fmu.doStep(host.time, 1e-3)
    finally:
        host.close()


def test_a_huge_step_and_a_huge_input_are_fmi3_error(fmu3):
    import warnings

    host = Host3(fmu3["Vehicle"], "vehicle").start()
    try:
        with pytest.raises(FMICallException) as info:
            host.fmu.doStep(0.0, 1e6)
        assert (info.value.function, info.value.status) == ("fmi3DoStep", ERROR)
        assert "more than the limit of" in host.messages(ERROR)[-2]
        host.fmu.reset()
        host.start()
        host.set({"w[1]": 1e308})
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            with pytest.raises(FMICallException) as info:
                host.get(["F[1]"])
        assert (info.value.function, info.value.status) == ("fmi3GetFloat64", ERROR)
        assert host.messages(ERROR)[-2].startswith("[vehicle] output F[1] = inf at t = 0.0 s "
                                                   "is not finite: the largest input is w[1]")
    finally:
        host.close()


def test_calls_pythonfmu3_does_not_implement_are_fmi3_error_not_an_abort(fmu3):
    """pythonfmu3 throws a C++ exception through extern "C" for, e.g., fmi3GetFloat32
    (std::terminate: the host aborts); the shim answers fmi3Error with a message."""
    host = Host3(fmu3["Vehicle"], "vehicle").start()
    try:
        with pytest.raises(FMICallException) as info:
            host.fmu.getFloat32([0])
        assert info.value.status == ERROR
        assert "fmi3GetFloat32 is not supported by this FMU" in host.messages(ERROR)[-1]
    finally:
        host.close()


@pytest.fixture(scope="module")
def host3(tmp_path_factory):
    """tests/native/host3.c, a minimal FMI 3.0 C host, compiled with $CC, gcc or cc."""
    import os
    import subprocess
    from pathlib import Path

    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if not cc:
        pytest.skip("no C compiler ($CC, gcc, cc) to build the native test host")
    exe = tmp_path_factory.mktemp("host3") / "host3"
    source = Path(__file__).parent / "native" / "host3.c"
    run = subprocess.run([cc, "-O2", "-o", str(exe), str(source), "-ldl"],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    return exe


@pytest.mark.parametrize("mode", ["unload", "exit"])
def test_a_native_host_loads_the_fmi3_fmu_without_preloading(fmu3, host3, mode, tmp_path):
    """No Python in the host, an empty environment (no LD_PRELOAD, no PYTHONHOME): pythonfmu3's
    binary alone fails to load ("undefined symbol: _Py_NoneStruct"); with the shim the run
    exits 0, with its output to a file or to /dev/null, and z_b after 100 steps equals the
    one under fmpy bit for bit."""
    import subprocess

    md = read_model_description(str(fmu3["Vehicle"]))
    folder = tmp_path / "Vehicle"
    with zipfile.ZipFile(fmu3["Vehicle"]) as z:
        z.extractall(folder)
    vr = next(v.valueReference for v in md.modelVariables if v.name == "z_b")
    argv = [str(host3), str(folder), md.coSimulation.modelIdentifier, md.guid, "100", str(vr),
            mode]
    env = {"PATH": "/usr/bin:/bin"}
    run = subprocess.run(argv, capture_output=True, text=True, timeout=120, env=env)
    assert run.returncode == 0, run.stdout[-2000:] + run.stderr[-2000:]
    value = float(next(line for line in run.stdout.splitlines()
                       if line.startswith("value ")).split()[1])
    quiet = subprocess.run(argv, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                           timeout=120, env=env)
    assert quiet.returncode == 0
    reference = Host3(fmu3["Vehicle"], "vehicle").start()
    try:
        reference.step(1e-3, 100)
        assert _bits([value]) == _bits(reference.get(["z_b"]))
    finally:
        reference.close()


CYCLE = r"""
import shutil, sys
from fmpy import extract, read_model_description
from fmpy.fmi3 import FMU3Slave

path = sys.argv[1]
md = read_model_description(path)
folder = extract(path)
fmu = FMU3Slave(guid=md.guid, unzipDirectory=folder,
                modelIdentifier=md.coSimulation.modelIdentifier, instanceName="cycle")
fmu.instantiate(logMessage=lambda *args: None)
fmu.enterInitializationMode(startTime=0.0)
fmu.exitInitializationMode()
for k in range(3):
    fmu.doStep(k * 1e-3, 1e-3)
fmu.terminate()
fmu.freeInstance()
shutil.rmtree(folder, ignore_errors=True)
print("ok")
"""


def _cycles(fmu3, tmp_path, n: int) -> list[str]:
    """``n`` load/instantiate/step/free cycles, each in its own process (both FMUs in
    turn); the failures, as 'cycle k: exit status, last stderr line'."""
    import subprocess
    import sys

    script = tmp_path / "cycle.py"
    script.write_text(CYCLE)
    failures = []
    for k in range(n):
        path = fmu3[NAMES[k % 2]]
        run = subprocess.run([sys.executable, str(script), str(path)], capture_output=True,
                             text=True, timeout=120, cwd=tmp_path)
        if run.returncode != 0 or run.stdout.strip() != "ok":
            last = (run.stderr.strip().splitlines() or [""])[-1]
            failures.append(f"cycle {k}: exit status {run.returncode}, {last}")
    return failures


def test_load_step_free_cycles_exit_cleanly(fmu3, tmp_path):
    assert _cycles(fmu3, tmp_path, 3) == []                # 500: the slow test below


@pytest.mark.slow
def test_500_load_step_free_cycles_never_abort(fmu3, tmp_path):
    """The brief: 500 cycles in separate processes, no abort (pythonfmu3 0.3.4 alone:
    "corrupted double-linked list" about 1 in 200)."""
    assert _cycles(fmu3, tmp_path, 500) == []


@pytest.mark.slow
def test_valgrind_sees_no_use_after_free_at_exit(fmu3, tmp_path):
    """pythonfmu3 alone: valgrind reports "Invalid read ... in finalizePythonInterpreter ...
    inside a block of size 128 free'd ... by __run_exit_handlers" at every exit (the static
    PyState destroyed twice); with the shim it reports nothing in pythonfmu3's library."""
    import os
    import subprocess
    import sys

    if not shutil.which("valgrind"):
        pytest.skip("no valgrind")
    script = tmp_path / "cycle.py"
    script.write_text(CYCLE)
    run = subprocess.run(["valgrind", "--leak-check=no", sys.executable, str(script),
                          str(fmu3["Vehicle"])], capture_output=True, text=True, timeout=600,
                         cwd=tmp_path, env={**os.environ, "PYTHONMALLOC": "malloc"})
    assert run.stdout.strip() == "ok", run.stderr[-3000:]
    assert "finalizePythonInterpreter" not in run.stderr
    assert "_pythonfmu.so" not in "\n".join(line for line in run.stderr.splitlines()
                                            if "Invalid" in line or " at 0x" in line)


def test_without_the_shim_marked_failures_are_one_fmi3_fatal_message(tmp_path):
    """No C compiler at build time: pythonfmu3's binary alone; the failure is fmi3Fatal and
    its explanations travel in the one fatal message (fmi3_adapter.UnitAdapter3.leaving)."""
    from vrcosim.fmus.build import shim_status
    from vrcosim.fmus.build3 import build_fmu3

    path = build_fmu3("Vehicle", tmp_path, shim=False)
    assert shim_status(path).startswith("off")
    with zipfile.ZipFile(path) as z:
        assert "binaries/x86_64-linux/Vehicle_pythonfmu.so" not in z.namelist()
    host = Host3(path, "vehicle")
    try:
        host.fmu.enterInitializationMode(startTime=0.0)
        host.set({"m_b": -1.0})
        with pytest.raises(FMICallException) as info:
            host.fmu.exitInitializationMode()
        assert info.value.status == FATAL
        fatal, = host.messages(FATAL)
        assert "invalid vehicle parameter m_b = -1.0: must be positive" in fatal, fatal
        assert "vehicle FMU: fmi3ExitInitializationMode failed: 1 invalid vehicle " \
               "parameter(s)" in fatal, fatal
    finally:
        host.close()
