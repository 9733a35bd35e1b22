"""Issue 15's speed benchmark: every target measured side by side in one run.

Rows (all at h = dt = 1 ms; "numpy" and "kernel" are ``VRCOSIM_KERNEL=numpy`` and ``=c``,
so whatever the installed code compiles -- pavement step, vehicle, fused monolithic step --
is what the "kernel" column runs):

* **default scenario** -- the monolithic solver's bare step (``evaluate`` + ``advance``;
  with the fused kernel one ``CoupledKernel.steps`` call per step, no output row),
  the monolithic run loop (``run_monolithic``: output row, finite check, recorder), and
  every FMU master of the jacobi family through fmpy and the FMUs (``jacobi``,
  ``jacobi-lagged`` and any master added to ``MASTERS`` later, e.g. a lean path);
* **coupling** -- "self" and "full" at 10x10, 20x20, 40x20, 100x30 modes, monolithic run
  loop;
* **FMI floor** -- the same dependency-ordered exchange (vehicle x, y, vx -> pavement;
  pavement w, wdot -> vehicle; vehicle F -> pavement; 2 doStep; 3 get + 3 set + 2 doStep
  calls, the same variable counts) over two do-nothing pythonfmu FMUs under fmpy: through
  fmpy's ``getReal``/``setReal`` and with preallocated ctypes arrays;
* **libcosim** -- libcosimpy on the same FMUs and scenario (the scenario exported as SSP),
  ``simulate_until`` timed, against our masters; the end state is compared with our
  ``jacobi-lagged`` (libcosim's fixed-step algorithm is the lagged Jacobi).

Timing: CPU time (``time.process_time``, every thread of this process: libcosim's worker
threads count) of the stepping loop only, from the end of the first step to the end of
the last (our masters: the progress callback; libcosim: ``step(1)`` first, untimed, then
``simulate_until``), so set-up, FMU instantiation and initialisation are left out. Wall
time is recorded too. Every configuration runs once per block, ``--repeat`` blocks,
numpy/kernel order alternating between blocks; min and median over the blocks.
``OPENBLAS_NUM_THREADS=1`` is set before numpy is imported.

    python benchmarks/bench_speed.py [--seconds 2] [--repeat 7] [--quick] [--out FILE.md]
        [--sections default coupling floor libcosim] [--sizes 10x10 ...] [--masters jacobi ...]
"""
from __future__ import annotations

import os

os.environ["OPENBLAS_NUM_THREADS"] = "1"   # before numpy: idle BLAS threads not counted

import argparse                 # noqa: E402
import platform                 # noqa: E402
import shutil                   # noqa: E402
import statistics               # noqa: E402
import subprocess               # noqa: E402
import sys                      # noqa: E402
import tempfile                 # noqa: E402
import time                     # noqa: E402
from dataclasses import dataclass, field  # noqa: E402
from pathlib import Path        # noqa: E402
from typing import Callable, Optional  # noqa: E402

__all__ = ["StepClock", "Samples", "machine_description", "machine_markdown", "markdown_table",
           "fmt_us", "build_noop_pair", "FloorPair", "fmu_masters", "targets", "main"]

#: the kernel switch (vrcosim.fmus.kernel.ENV) and its two values, labelled
KERNELS = {"numpy": "numpy", "kernel": "c"}
#: coupling cases: label -> (NM, NN)
SIZES = {"10x10": (10, 10), "20x20": (20, 20), "40x20": (40, 20), "100x30": (100, 30)}
#: masters of the registry that are not a plain fixed-step exchange over the FMUs
_NOT_JACOBI = {"gauss-seidel", "iterative", "monolithic"}
STEP = 1e-3       # s, the communication step and the units' internal step
NS = 1_000_000_000


# --------------------------------------------------------------------------- timing
class StepClock:
    """Progress callback ``(done, total)``: CPU and wall time from the first completed
    step to the last, so set-up and the first step are left out."""

    def __init__(self):
        self.first = self.last = None
        self.steps = 0

    def __call__(self, done: int, total: int) -> None:
        now = (time.process_time(), time.perf_counter())
        if done == 1:
            self.first = now
        self.last, self.steps = now, done

    def us_per_step(self) -> tuple[float, float]:
        """Return (CPU, wall) us per step over the timed steps."""
        if self.first is None or self.steps < 2:
            raise RuntimeError(f"too few steps timed ({self.steps}); raise --seconds")
        n = self.steps - 1
        return ((self.last[0] - self.first[0]) / n * 1e6, (self.last[1] - self.first[1]) / n * 1e6)


@dataclass
class Samples:
    """CPU and wall us/step of repeated runs of one configuration."""

    cpu: list = field(default_factory=list)
    wall: list = field(default_factory=list)
    note: str = ""

    def add(self, cpu: float, wall: float) -> None:
        self.cpu.append(cpu)
        self.wall.append(wall)

    @property
    def min(self) -> float:
        return min(self.cpu)

    @property
    def median(self) -> float:
        return statistics.median(self.cpu)


def fmt_us(value: Optional[float]) -> str:
    """Format us/step for the table: 1 decimal below 1000, none above; "-" for None."""
    if value is None:
        return "-"
    return f"{value:.1f}" if abs(value) < 1000 else f"{value:.0f}"


def fmt_ratio(value: Optional[float]) -> str:
    return "-" if value is None else f"{value:.2f}"


# --------------------------------------------------------------------------- tables
def markdown_table(headers: list, rows: list) -> str:
    """Return a GitHub Markdown table; every row must have ``len(headers)`` cells.

    Cells are converted with ``str``; ``|`` in a cell is escaped.
    """
    for k, row in enumerate(rows):
        if len(row) != len(headers):
            raise ValueError(f"rows[{k}] has {len(row)} cells, headers {len(headers)}: {row!r}")

    def line(cells):
        return "| " + " | ".join(str(c).replace("|", "\\|") for c in cells) + " |"

    return "\n".join([line(headers), "|" + "|".join("---" for _ in headers) + "|"]
                     + [line(r) for r in rows])


def _cpu_info(cpuinfo: str) -> tuple[str, set]:
    model, flags = "unknown", set()
    for raw in cpuinfo.splitlines():
        key, _, value = raw.partition(":")
        key = key.strip()
        if key == "model name" and model == "unknown":
            model = value.strip()
        elif key == "flags" and not flags:
            flags = set(value.split())
    return model, flags


def _blas() -> str:
    import numpy as np

    try:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        text = f"{blas.get('name')} {blas.get('version')}"
        conf = blas.get("openblas configuration")
        return f"{text} ({conf.split(' ', 2)[-1].strip()})" if conf else text
    except Exception as err:   # numpy < 1.25 or another layout
        return f"unknown ({type(err).__name__})"


def _gcc() -> str:
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if not cc:
        return "none"
    try:
        out = subprocess.run([cc, "--version"], capture_output=True, text=True, timeout=10).stdout
    except (OSError, subprocess.SubprocessError) as err:
        return f"{cc}: {err}"
    return out.splitlines()[0] if out else cc


def machine_description(cpuinfo: Optional[str] = None) -> dict:
    """Describe this machine and software stack: ``{label: text}`` in display order.

    Parameters
    ----------
    cpuinfo : str, optional
        Contents of ``/proc/cpuinfo`` (read from the file by default; "" off Linux).
    """
    if cpuinfo is None:
        try:
            cpuinfo = Path("/proc/cpuinfo").read_text()
        except OSError:
            cpuinfo = ""
    import numpy as np

    model, flags = _cpu_info(cpuinfo)
    wanted = ["avx2", "fma", "avx512f"]
    from vrcosim.fmus import kernel

    try:
        load = "%.2f %.2f %.2f" % os.getloadavg()
    except OSError:
        load = "unknown"
    return {
        "CPU": model,
        "cores (os.cpu_count)": str(os.cpu_count()),
        "ISA flags": " ".join(f"{f}{'+' if f in flags else '-'}" for f in wanted),
        "load average (1, 5, 15 min) at start": load,
        "platform": platform.platform(),
        "Python": platform.python_version(),
        "numpy": np.__version__,
        "BLAS": _blas(),
        "OPENBLAS_NUM_THREADS": os.environ.get("OPENBLAS_NUM_THREADS", "unset"),
        "C compiler": _gcc(),
        "kernel (VRCOSIM_KERNEL=c)": _kernel_report(kernel),
    }


def _kernel_report(kernel) -> str:
    saved = os.environ.get(kernel.ENV)
    os.environ[kernel.ENV] = "c"
    try:
        kernel.load_library()
        return kernel.kernel_report()
    finally:
        _restore(kernel.ENV, saved)


def _restore(name: str, value: Optional[str]) -> None:
    if value is None:
        os.environ.pop(name, None)
    else:
        os.environ[name] = value


def machine_markdown(desc: dict) -> str:
    """Format :func:`machine_description` as a Markdown bullet list."""
    return "\n".join(f"- {k}: {v}" for k, v in desc.items())


# --------------------------------------------------------------------------- our paths
def fmu_masters() -> list:
    """Our FMU masters to time: jacobi, jacobi-lagged and any master registered later
    that is not an iterating or in-process one (e.g. a lean path)."""
    from vrcosim.cosim.masters import MASTERS

    return [name for name in MASTERS if name not in _NOT_JACOBI]


def _scenario(seconds: float, overrides=()):
    from vrcosim.scenario import load_scenario

    return load_scenario(None, [f"simulation.stop_time={seconds}",
                                f"simulation.communication_step={STEP}", *overrides])


def mono_bare(scenario) -> tuple[float, float, str]:
    """CPU and wall us/step of the bare monolithic step loop, and the kernel path used."""
    from vrcosim.cosim.monolithic import MonolithicSolver

    solver = MonolithicSolver(scenario.vehicle, scenario.pavement)
    n = int(round(scenario.simulation.stop_time / solver.dt))
    if solver.fused is not None:
        # the fused step: one C call per step, no output row (the monolithic master's
        # stepping at h = dt, MonolithicMaster._fused_steps)
        fused = solver.fused
        state = fused.new_state()
        fused.steps(state, 1)
        steps = fused.steps
        c0, w0 = time.process_time(), time.perf_counter()
        for _ in range(n - 1):
            steps(state, 1)
        c1, w1 = time.process_time(), time.perf_counter()
        path = f"pavement={solver.kernel_path} vehicle={solver.vehicle_kernel_path} fused=True"
    else:
        state = solver.advance(solver.initial_state(), solver.evaluate(solver.initial_state()))
        evaluate, advance = solver.evaluate, solver.advance
        c0, w0 = time.process_time(), time.perf_counter()
        for _ in range(n - 1):
            state = advance(state, evaluate(state))
        c1, w1 = time.process_time(), time.perf_counter()
        path = f"pavement={solver.kernel_path} vehicle={solver.vehicle_kernel_path}"
    return (c1 - c0) / (n - 1) * 1e6, (w1 - w0) / (n - 1) * 1e6, path


def mono_run(scenario):
    """CPU and wall us/step of ``run_monolithic`` (output rows included); its recorder."""
    from vrcosim.apps.run import run_monolithic

    clock = StepClock()
    rec = run_monolithic(scenario.vehicle, scenario.pavement, scenario.simulation.stop_time,
                         progress=clock)
    return (*clock.us_per_step(), rec)


def kernel_note(info: dict) -> str:
    """Which step ran, from a recorder's ``info``: ``"pavement=c"`` (monolithic: every
    entry of ``info["kernel"]`` but the report) or ``"vehicle=c pavement=numpy"`` (FMU
    masters: the first word of each FMU's bundled kernel report); "" if not recorded."""
    if isinstance(info.get("kernel"), dict):
        return " ".join(f"{k}={v}" for k, v in info["kernel"].items() if k != "report")
    fmus = info.get("fmus")
    if isinstance(fmus, dict):
        return " ".join(f"{name}={str(u.get('kernel', '?')).split(':')[0]}"
                        for name, u in fmus.items())
    return ""


def fmu_run(master: str, scenario, paths):
    """CPU and wall us/step of ``master`` through the FMUs; its recorder."""
    from vrcosim.apps.run import run_master

    clock = StepClock()
    rec = run_master(master, scenario, paths, progress=clock)
    return (*clock.us_per_step(), rec)


# --------------------------------------------------------------------------- FMI floor
_NOOP_FMU = '''\
from pythonfmu import Fmi2Causality, Fmi2Slave, Real

N = {n}
INPUTS, OUTPUTS = {inputs!r}, {outputs!r}


class {cls}(Fmi2Slave):
    """Inputs {inputs}[i]; outputs {outputs}[i]; do_step does nothing."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.values = {{}}
        ports = [(p, Fmi2Causality.input) for p in INPUTS] + \
            [(p, Fmi2Causality.output) for p in OUTPUTS]
        for port, causality in ports:
            for i in range(1, N + 1):
                name = f"{{port}}[{{i}}]"
                # outputs hold distinct values, so a transfer is visible
                self.values[name] = 0.0 if causality == Fmi2Causality.input else {base} + len(self.values)
                self.register_variable(Real(
                    name, causality=causality, getter=lambda name=name: self.values[name],
                    **({{"setter": lambda v, name=name: self.values.__setitem__(name, v)}}
                       if causality == Fmi2Causality.input else {{}})))

    def do_step(self, current_time, step_size):
        return True
'''
#: role -> (class name, input ports, output ports, first output value) of a do-nothing FMU
_NOOP_ROLES = {"vehicle": ("NoopVehicle", ("w", "wdot"), ("x", "y", "vx", "F"), 100.0),
               "pavement": ("NoopPavement", ("F", "x", "y", "vx"), ("w", "wdot"), 200.0)}


def build_noop_pair(out_dir, n: int = 4) -> dict:
    """Build the do-nothing vehicle and pavement FMUs of ``n`` wheels into ``out_dir``.

    Returns ``{"vehicle": path, "pavement": path}``. Each has our interface's per-wheel
    ports (vehicle: inputs w, wdot, outputs x, y, vx, F; pavement the converse) as plain
    pythonfmu Reals and a ``do_step`` that does nothing: what remains of a step is the
    FMI crossing and pythonfmu's per-variable cost. Inputs start at 0, outputs hold
    constant distinct values (vehicle 100 + k, pavement 200 + k), so that a transfer can
    be seen.
    """
    from pythonfmu.builder import FmuBuilder

    if n < 1:
        raise ValueError(f"n = {n!r}: need at least one wheel")
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = {}
    for role, (cls, inputs, outputs, base) in _NOOP_ROLES.items():
        stage = Path(tempfile.mkdtemp(prefix="noop_fmu_"))
        saved = list(sys.path)
        try:
            # the module name is the model identifier: one per role, built once
            source = stage / f"{cls.lower()}.py"
            source.write_text(_NOOP_FMU.format(n=n, cls=cls, inputs=list(inputs),
                                               outputs=list(outputs), base=base))
            paths[role] = Path(FmuBuilder.build_FMU(source, dest=out_dir / f"{cls}.fmu"))
        finally:
            sys.path[:] = saved
            sys.modules.pop(cls.lower(), None)
            shutil.rmtree(stage, ignore_errors=True)
    return paths


class FloorPair:
    """The two do-nothing FMUs instantiated under fmpy, ready to step.

    :meth:`run` does ``steps`` exchanges in dependency order: get vehicle (x, y, vx) ->
    set pavement; get pavement (w, wdot) -> set vehicle; get vehicle F -> set pavement;
    doStep both. ``lean=False`` through fmpy's ``getReal``/``setReal`` (lists, new
    ctypes arrays per call), ``lean=True`` with preallocated ctypes arrays passed straight
    from each get to its set.
    """

    def __init__(self, paths: dict, n: int = 4):
        from fmpy import extract, read_model_description
        from fmpy.fmi2 import FMU2Slave

        self.n = n
        self.dirs, self.units, vr = [], {}, {}
        for role in ("vehicle", "pavement"):
            md = read_model_description(str(paths[role]))
            folder = extract(str(paths[role]))
            self.dirs.append(folder)
            unit = FMU2Slave(guid=md.guid, unzipDirectory=folder,
                             modelIdentifier=md.coSimulation.modelIdentifier, instanceName=role)
            unit.instantiate()
            unit.setupExperiment(startTime=0.0)
            unit.enterInitializationMode()
            unit.exitInitializationMode()
            self.units[role] = unit
            vr[role] = {v.name: v.valueReference for v in md.modelVariables}

        def refs(role, ports):
            return [vr[role][f"{p}[{i}]"] for p in ports for i in range(1, n + 1)]

        self.refs = {"geometry": (refs("vehicle", "x y vx".split()), refs("pavement", "x y vx".split())),
                     "deflection": (refs("pavement", ["w", "wdot"]), refs("vehicle", ["w", "wdot"])),
                     "force": (refs("vehicle", ["F"]), refs("pavement", ["F"]))}
        self.t = 0.0

    def run(self, steps: int, lean: bool) -> tuple[float, float]:
        """Return CPU and wall us/step of ``steps`` exchanges + doSteps."""
        import ctypes

        veh, pav = self.units["vehicle"], self.units["pavement"]
        (g_src, g_dst), (d_src, d_dst), (f_src, f_dst) = (self.refs[k] for k in
                                                          ("geometry", "deflection", "force"))
        t, h = self.t, STEP
        if lean:
            uint, real = ctypes.c_uint, ctypes.c_double
            arrays = [((uint * len(s))(*s), (uint * len(d))(*d), (real * len(s))(), len(s))
                      for s, d in ((g_src, g_dst), (d_src, d_dst), (f_src, f_dst))]
            (gs, gd, gb, gn), (ds, dd, db, dn), (fs, fd, fb, fn) = arrays
            vget, vset, vstep, vc = veh.fmi2GetReal, veh.fmi2SetReal, veh.fmi2DoStep, veh.component
            pget, pset, pstep, pc = pav.fmi2GetReal, pav.fmi2SetReal, pav.fmi2DoStep, pav.component
            c0, w0 = time.process_time(), time.perf_counter()
            for _ in range(steps):
                vget(vc, gs, gn, gb)
                pset(pc, gd, gn, gb)
                pget(pc, ds, dn, db)
                vset(vc, dd, dn, db)
                vget(vc, fs, fn, fb)
                pset(pc, fd, fn, fb)
                vstep(vc, t, h, 1)
                pstep(pc, t, h, 1)
                t += h
        else:
            c0, w0 = time.process_time(), time.perf_counter()
            for _ in range(steps):
                pav.setReal(g_dst, veh.getReal(g_src))
                veh.setReal(d_dst, pav.getReal(d_src))
                pav.setReal(f_dst, veh.getReal(f_src))
                veh.doStep(t, h)
                pav.doStep(t, h)
                t += h
        c1, w1 = time.process_time(), time.perf_counter()
        self.t = t
        return (c1 - c0) / steps * 1e6, (w1 - w0) / steps * 1e6

    def close(self) -> None:
        for unit in self.units.values():
            try:
                unit.terminate()
                unit.freeInstance()
            except Exception:   # pragma: no cover - best effort on the way out
                pass
        for folder in self.dirs:
            shutil.rmtree(folder, ignore_errors=True)


# --------------------------------------------------------------------------- libcosim
def libcosim_available() -> Optional[str]:
    """None if libcosimpy imports, else why not."""
    try:
        from libcosimpy.CosimExecution import CosimExecution  # noqa: F401
    except (ImportError, OSError) as err:
        return f"{type(err).__name__}: {err}"
    return None


def libcosim_run(ssp: Path, stop_time: float, outputs: Optional[dict]):
    """Run the SSP in libcosim at 1 ms to ``stop_time``; time the stepping.

    ``outputs`` is ``{instance: [output names]}``. Returns CPU us/step, wall us/step and
    ``{"instance.name": value}`` at the stop time (libcosim's last-value observer, which
    reads every variable of every slave after each step, as our masters record every
    output). ``outputs=None``: no observer (libcosim then reads only the connected
    outputs), values ``{}``. The first step (libcosim initialises the slaves there) is
    taken before the clock starts.
    """
    from libcosimpy.CosimExecution import CosimExecution
    from libcosimpy.CosimObserver import CosimObserver

    ex = CosimExecution.from_ssp_file(str(ssp), int(round(STEP * NS)))
    if outputs is not None:
        last = CosimObserver.create_last_value()
        ex.add_observer(last)
    steps = int(round(stop_time / STEP))
    if not ex.step(1):
        raise RuntimeError("libcosim: the first step failed")
    c0, w0 = time.process_time(), time.perf_counter()
    ok = ex.simulate_until(steps * int(round(STEP * NS)))
    c1, w1 = time.process_time(), time.perf_counter()
    if not ok or ex.status().current_time != steps * int(round(STEP * NS)):
        raise RuntimeError(f"libcosim stopped at {ex.status().current_time} ns")
    values = {}
    for inst, names in (outputs or {}).items():
        i = ex.slave_index_from_instance_name(inst)
        vr = {v.name.decode(): v.reference for v in ex.slave_variables(i)}
        got = last.last_real_values(i, [vr[n] for n in names])
        values.update({f"{inst}.{n}": float(v) for n, v in zip(names, got)})
    return (c1 - c0) / (steps - 1) * 1e6, (w1 - w0) / (steps - 1) * 1e6, values


def _state_outputs():
    """``{instance: [outputs without direct feedthrough]}`` of the default system: the
    ones libcosim's observer and our rows read at the same point of the step."""
    from vrcosim.fmus import interface

    return {inst: [v.name for v in interface.outputs(table) if not v.depends_on]
            for inst, table in (("vehicle", interface.VEHICLE), ("pavement", interface.PAVEMENT))}


def max_rel_difference(values: dict, recorder) -> float:
    """Largest |libcosim - ours| / max(|ours| over the run, tiny) over ``values``'
    columns, at the last row of ``recorder``."""
    import numpy as np

    worst = 0.0
    for col, v in values.items():
        series = np.asarray(recorder[col], dtype=float)
        scale = float(np.abs(series).max()) or 1.0
        worst = max(worst, abs(v - float(series[-1])) / scale)
    return worst


# --------------------------------------------------------------------------- targets
def targets(res: dict) -> list:
    """Issue 15's targets against the measured minima: rows (target, measured, met).

    ``res`` maps (section, case, path, kernel) -> :class:`Samples`; missing entries give
    "not measured".
    """
    def get(*key):
        s = res.get(key)
        return s.min if s is not None and s.cpu else None

    rows = []

    def check(text, value, limit, unit="µs/step", better="below"):
        if value is None:
            rows.append((text, "not measured", "-"))
            return
        met = value <= limit if better == "below" else value >= limit
        shown = f"{fmt_us(value)} {unit}" if unit == "µs/step" else f"{value:.2f}{unit}"
        rows.append((text, shown, "yes" if met else "**no**"))

    jac = get("default", "10x10 full", "jacobi", "kernel")
    bare = get("default", "10x10 full", "monolithic (bare step)", "kernel")
    loop = get("default", "10x10 full", "monolithic (run loop)", "kernel")
    check("FMU jacobi ≤ 50 µs/step (≥ 20× real time), kernel", jac, 50.0)
    check("monolithic ≤ 20 µs/step (≥ 50× real time), bare step, kernel", bare, 20.0)
    check("monolithic ≤ 20 µs/step, run loop with output rows, kernel", loop, 20.0)
    check("FMU jacobi / monolithic (run loop) ≤ 3, kernel",
          jac / loop if jac and loop else None, 3.0, unit="×")
    check("FMU jacobi / monolithic (bare step) ≤ 3, kernel",
          jac / bare if jac and bare else None, 3.0, unit="×")
    check('"self" 100x30 monolithic ≤ 30 µs/step, kernel',
          get("coupling", "100x30 self", "monolithic (run loop)", "kernel"), 30.0)
    for size in SIZES:
        n = get("coupling", f"{size} full", "monolithic (run loop)", "numpy")
        k = get("coupling", f"{size} full", "monolithic (run loop)", "kernel")
        check(f'"full" {size}: kernel not slower than numpy (numpy/kernel ≥ 1)',
              n / k if n and k else None, 1.0, unit="×", better="above")
    theirs = get("libcosim", "10x10 full", "libcosim", "kernel")
    for label, ours in (("jacobi-lagged (libcosim's algorithm)",
                         get("libcosim", "10x10 full", "our jacobi-lagged", "kernel")),
                        ("jacobi (the default)", jac)):
        check(f"libcosim / our {label} ≥ 2 (same FMUs, kernel)",
              theirs / ours if ours and theirs else None, 2.0, unit="×", better="above")
    return rows


# --------------------------------------------------------------------------- the run
def _noted(result) -> tuple:
    cpu, wall, rec = result
    return cpu, wall, kernel_note(rec.info)


@dataclass
class Job:
    key: tuple                       # (section, case, path, kernel label)
    run: Callable                    # () -> (cpu us, wall us[, extra])


def _with_kernel(label: str, fn: Callable) -> Callable:
    from vrcosim.fmus import kernel

    def run():
        saved = os.environ.get(kernel.ENV)
        os.environ[kernel.ENV] = KERNELS[label]
        try:
            return fn()
        finally:
            _restore(kernel.ENV, saved)
    return run


def plan(args, paths, workdir: Path, kernels: list) -> tuple[list, dict]:
    """The jobs of one block, grouped so that numpy and kernel of one configuration are
    adjacent; and the objects to close afterwards."""
    jobs, context = [], {"floor": None, "lagged": {}}
    sections = set(args.sections)
    sc = _scenario(args.seconds)
    if "default" in sections:
        for path, fn in [("monolithic (bare step)", lambda: mono_bare(sc)),
                         ("monolithic (run loop)", lambda: _noted(mono_run(sc)))] + \
                [(m, (lambda m=m: _noted(fmu_run(m, sc, paths)))) for m in args.masters]:
            for k in kernels:
                jobs.append(Job(("default", "10x10 full", path, k), _with_kernel(k, fn)))
    if "coupling" in sections:
        for size in args.sizes:
            nm, nn = SIZES[size]
            for coupling in ("self", "full"):
                case = _scenario(args.seconds, [f"pavement.NM={nm}", f"pavement.NN={nn}",
                                                f'pavement.modal_coupling="{coupling}"'])
                for k in kernels:
                    jobs.append(Job(("coupling", f"{size} {coupling}", "monolithic (run loop)", k),
                                    _with_kernel(k, lambda case=case: _noted(mono_run(case)))))
    if "floor" in sections:
        from vrcosim.fmus.interface import DEFAULT_LOADS

        floor = FloorPair(build_noop_pair(workdir / "noop", DEFAULT_LOADS), DEFAULT_LOADS)
        context["floor"] = floor
        steps = int(round(args.seconds / STEP))
        for lean, path in ((False, "fmpy getReal/setReal"), (True, "preallocated ctypes")):
            jobs.append(Job(("floor", "do-nothing FMUs", path, "-"),
                            lambda lean=lean: floor.run(steps, lean)))
    if "libcosim" in sections:
        why = libcosim_available()
        if why is not None:
            print(f"libcosim section skipped: {why}", file=sys.stderr)
        else:
            from libcosimpy.CosimLogging import CosimLogLevel, log_output_level

            from vrcosim.scenario.ssp import export_ssp

            log_output_level(CosimLogLevel.WARNING)
            ssp = export_ssp(sc, workdir / "default.ssp", paths)
            outputs = _state_outputs()
            for k in kernels:
                def lagged(k=k):
                    cpu, wall, rec = fmu_run("jacobi-lagged", sc, paths)
                    context["lagged"][k] = rec
                    return cpu, wall, kernel_note(rec.info)

                def cosim(k=k):
                    cpu, wall, values = libcosim_run(ssp, sc.simulation.stop_time, outputs)
                    rec = context["lagged"].get(k)
                    if rec is not None:
                        context.setdefault("diff", {})[k] = max(
                            context.get("diff", {}).get(k, 0.0), max_rel_difference(values, rec))
                    return cpu, wall

                jobs.append(Job(("libcosim", "10x10 full", "our jacobi-lagged", k),
                                _with_kernel(k, lagged)))
                jobs.append(Job(("libcosim", "10x10 full", "libcosim", k), _with_kernel(k, cosim)))
                jobs.append(Job(("libcosim", "10x10 full", "libcosim (no observer)", k),
                                _with_kernel(k, lambda: libcosim_run(ssp, sc.simulation.stop_time,
                                                                     None)[:2])))
    return jobs, context


def run_blocks(jobs: list, repeat: int, log=print) -> dict:
    """Run every job once per block, ``repeat`` blocks; numpy/kernel order alternating
    between blocks (pairs of adjacent jobs that differ only in the kernel swap)."""
    res = {job.key: Samples() for job in jobs}
    groups = []                       # consecutive jobs of one configuration
    for job in jobs:
        if groups and groups[-1][0].key[:3] == job.key[:3]:
            groups[-1].append(job)
        else:
            groups.append([job])
    for r in range(repeat):
        order = [job for group in groups for job in (group[::-1] if r % 2 else group)]
        for job in order:
            got = job.run()
            res[job.key].add(got[0], got[1])
            if len(got) > 2 and got[2] and got[2] not in res[job.key].note.split("; "):
                res[job.key].note = "; ".join(filter(None, [res[job.key].note, got[2]]))
        log(f"block {r + 1}/{repeat} done", file=sys.stderr, flush=True)
    return res


def report(res: dict, context: dict, machine: dict, load_after: str, args, elapsed: float) -> str:
    """The Markdown report: machine, main table, floor, libcosim, targets."""
    out = [f"## Speed benchmark (issue 15) -- `python benchmarks/bench_speed.py "
           f"{' '.join(args.argv)}`".rstrip() + "", "",
           f"{args.seconds:g} s simulated per run, {args.repeat} interleaved blocks, CPU µs "
           "per step of the stepping loop (set-up excluded), min / median over the blocks; "
           "× real time = 1000 µs / min. \"kernel\" = `VRCOSIM_KERNEL=c`.", "",
           "Machine:", "", machine_markdown({**machine, "load average at end": load_after,
                                              "benchmark wall time": f"{elapsed:.0f} s"}), ""]

    def pairs(section):
        cases = []
        for key in res:
            if key[0] == section and key[1:3] not in cases:
                cases.append(key[1:3])
        return cases

    rows = []
    for section in ("default", "coupling"):
        for case, path in pairs(section):
            n, k = res.get((section, case, path, "numpy")), res.get((section, case, path, "kernel"))
            rows.append([section, case, path,
                         fmt_us(n.min) if n else "-", fmt_us(n.median) if n else "-",
                         fmt_us(k.min) if k else "-", fmt_us(k.median) if k else "-",
                         fmt_ratio(n.min / k.min) if n and k else "-",
                         " / ".join(f"{1000 / s.min:.1f}" for s in (n, k) if s),
                         k.note if k else "-"])
    if rows:
        out += ["### Default scenario and coupling sizes", "",
                markdown_table(["section", "case", "path", "numpy min", "numpy med", "kernel min",
                                "kernel med", "numpy/kernel", "× real time (numpy / kernel)",
                                "kernel column ran"],
                               rows), ""]
        mono = {k: res.get(("default", "10x10 full", "monolithic (run loop)", k)) for k in KERNELS}
        bare = {k: res.get(("default", "10x10 full", "monolithic (bare step)", k)) for k in KERNELS}
        ratio_rows = []
        for path in [p for c, p in pairs("default") if not p.startswith("monolithic")]:
            cells = [path]
            for k in KERNELS:
                s = res.get(("default", "10x10 full", path, k))
                cells += [fmt_ratio(s.min / mono[k].min) if s and mono[k] else "-",
                          fmt_ratio(s.min / bare[k].min) if s and bare[k] else "-"]
            ratio_rows.append(cells)
        if ratio_rows:
            out += ["FMU path / monolithic (min / min):", "",
                    markdown_table(["master", "numpy: / run loop", "numpy: / bare step",
                                    "kernel: / run loop", "kernel: / bare step"], ratio_rows), ""]
    floor = [(path, res[key]) for key in res if key[0] == "floor" for path in [key[2]]]
    if floor:
        out += ["### FMI floor (do-nothing pythonfmu FMUs under fmpy, the same exchange: "
                "3 get + 3 set + 2 doStep per step)", "",
                markdown_table(["path", "min", "median", "wall min", "× real time"],
                               [[p, fmt_us(s.min), fmt_us(s.median), fmt_us(min(s.wall)),
                                 f"{1000 / s.min:.0f}"] for p, s in floor]), ""]
    lib = [k for k in KERNELS if ("libcosim", "10x10 full", "libcosim", k) in res]
    if lib:
        rows = []
        for k in lib:
            theirs = res[("libcosim", "10x10 full", "libcosim", k)]
            rows.append([k, "libcosim (simulate_until)", fmt_us(theirs.min), fmt_us(theirs.median),
                         fmt_us(min(theirs.wall)), "1.00",
                         f"{context.get('diff', {}).get(k, float('nan')):.1e}"])
            ours = [("libcosim without observer (connected outputs only)",
                     res.get(("libcosim", "10x10 full", "libcosim (no observer)", k)))]
            ours += [("our jacobi-lagged (same blocks)",
                     res.get(("libcosim", "10x10 full", "our jacobi-lagged", k)))]
            ours += [(f"our {p} (default section)", res.get(("default", "10x10 full", p, k)))
                     for c, p in pairs("default") if not p.startswith("monolithic")]
            for label, s in ours:
                if s is not None:
                    rows.append([k, label, fmt_us(s.min), fmt_us(s.median), fmt_us(min(s.wall)),
                                 fmt_ratio(theirs.min / s.min), ""])
        out += ["### Our masters vs libcosim (same FMUs, default scenario as SSP, 1 ms)", "",
                markdown_table(["kernel", "master", "CPU min", "CPU med", "wall min",
                                "libcosim / this (min)",
                                "max rel. diff to jacobi-lagged"], rows), "",
                "libcosim's CPU time includes its worker threads. \"max rel. diff\": "
                "|libcosim − jacobi-lagged| / the column's largest magnitude over the run, at "
                "the stop time, over every output without direct feedthrough (libcosim's "
                "observer reads the feedthrough outputs before the new inputs are set, so "
                "those differ by construction).", ""]
    out += ["### Targets (kernel, min of the blocks)", "",
            markdown_table(["target", "measured", "met"], [list(r) for r in targets(res)]), ""]
    return "\n".join(out)


def parse_args(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--seconds", type=float, default=None,
                        help="simulated time per run, s (default 2, --quick 0.3)")
    parser.add_argument("--repeat", type=int, default=None,
                        help="interleaved blocks (default 7, --quick 3)")
    parser.add_argument("--quick", action="store_true",
                        help="a subset (< 2 min): 0.3 s, 3 blocks, masters jacobi and "
                             "jacobi-lagged only, libcosim with the kernel only")
    parser.add_argument("--sections", nargs="*", default=["default", "coupling", "floor", "libcosim"],
                        choices=["default", "coupling", "floor", "libcosim"])
    parser.add_argument("--sizes", nargs="*", default=None, choices=list(SIZES))
    parser.add_argument("--masters", nargs="*", default=None,
                        help="FMU masters of the default section (default: jacobi, "
                             "jacobi-lagged and any non-iterating master registered later)")
    parser.add_argument("--out", type=Path, default=None, help="also write the Markdown here")
    args = parser.parse_args(argv)
    args.argv = list(sys.argv[1:] if argv is None else argv)
    if args.seconds is None:
        args.seconds = 0.3 if args.quick else 2.0
    if args.repeat is None:
        args.repeat = 3 if args.quick else 7
    if args.sizes is None:
        args.sizes = list(SIZES)
    if args.masters is None:
        args.masters = fmu_masters()
        if args.quick:
            args.masters = [m for m in args.masters if m in ("jacobi", "jacobi-lagged")] or args.masters
    if args.seconds < 3 * STEP:
        parser.error(f"--seconds {args.seconds}: at least {3 * STEP:g} s (3 steps)")
    if args.repeat < 1:
        parser.error(f"--repeat {args.repeat}: at least 1")
    return args


def main(argv=None, fmu_paths: Optional[dict] = None) -> str:
    """Run the benchmark; print and return the Markdown report.

    ``fmu_paths`` (``{"Vehicle": path, "Pavement": path}``) defaults to the cached build.
    """
    args = parse_args(argv)
    start = time.perf_counter()
    machine = machine_description()
    needs_fmus = bool({"default", "libcosim"} & set(args.sections))
    if fmu_paths is None and needs_fmus:
        from vrcosim.fmu_cache import fmu_paths as cached

        fmu_paths = cached()
    workdir = Path(tempfile.mkdtemp(prefix="bench_speed_"))
    context = {}
    try:
        jobs, context = plan(args, fmu_paths, workdir, list(KERNELS))
        if args.quick:    # libcosim: the kernel column only
            jobs = [j for j in jobs if not (j.key[0] == "libcosim" and j.key[3] == "numpy")]
        res = run_blocks(jobs, args.repeat)
    finally:
        if context.get("floor") is not None:
            context["floor"].close()
        shutil.rmtree(workdir, ignore_errors=True)
    try:
        load_after = "%.2f %.2f %.2f" % os.getloadavg()
    except OSError:
        load_after = "unknown"
    text = report(res, context, machine, load_after, args, time.perf_counter() - start)
    print(text)
    if args.out is not None:
        args.out.write_text(text + "\n")
    return text


if __name__ == "__main__":
    main()
