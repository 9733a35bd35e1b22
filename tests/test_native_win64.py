"""The win64 binaries: cross-compiled with mingw-w64 (fmus/native/win64.py), run under wine.

A Windows FMI host is ``tests/native/host.c`` cross-compiled with mingw-w64 (its
LoadLibrary path) and run under wine in a fresh prefix (one per test module, WINEDEBUG=-all).
The tool chain is tested first on ``tests/native/lag.c``, a first-order lag with both FMI
APIs, against the recurrence written here; then the native units (issue 22) built by
``vrcosim build-fmus --backend native``: every FMU holds linux64 and win64 binaries, no DLL
imports anything but Windows system DLLs, and the wine-hosted run of both FMUs for 2 s
equals the Linux binaries' run to 1e-12 of each column's range, for FMI 2.0 and 3.0.

A machine without ``x86_64-w64-mingw32-gcc`` (Debian: gcc-mingw-w64-x86-64) or wine
(Debian: wine64) skips these tests with that reason. The wine prefix's initialisation
(7 s on an idle machine, up to 30 s on the loaded shared one) is paid once per module;
the quick suite keeps the lag and the FMI 2.0 native runs under wine, ``-m slow`` adds FMI
3.0, the missing-DLL message and the rebuilds from ``sources/``.
"""
from __future__ import annotations

import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from vrcosim.fmus.native import win64

HERE = Path(__file__).parent
HOST_SOURCE = HERE / "native" / "host.c"
LAG_SOURCE = HERE / "native" / "lag.c"
LAG_Y0, LAG_TAU = 1.0, 0.5     # lag.c's start value of y and its time constant (s)
H = 1e-3                       # communication step (s)

pytestmark = pytest.mark.skipif(
    not sys.platform.startswith("linux"),
    reason="the win64 binaries are cross-compiled and run under wine on Linux")


# ------------------------------------------------------------ tools
@pytest.fixture(scope="module", autouse=True)
def _cross_compiler_of_the_user(native_builds_linux_only):
    """This module's builds and processes see ``$VRCOSIM_MINGW_CC`` as the user set it (the
    rest of the session builds Linux-only: tests/conftest.py)."""
    with pytest.MonkeyPatch.context() as mp:
        if native_builds_linux_only is None:
            mp.delenv(win64.ENV, raising=False)
        else:
            mp.setenv(win64.ENV, native_builds_linux_only)
        yield


def windows_path(path: Path) -> str:
    """``path`` as a Windows program under wine sees it: drive Z: is the Unix root."""
    return "Z:" + str(Path(path).resolve()).replace("/", "\\")


@pytest.fixture(scope="module")
def mingw() -> list[str]:
    cc = win64.find_cross_compiler()
    if cc is None:
        pytest.skip(f"no {win64.TRIPLET}-gcc (Debian: gcc-mingw-w64-x86-64): "
                    "no win64 binaries to test")
    return cc


@pytest.fixture(scope="module")
def wine(tmp_path_factory):
    """A fresh wine prefix, initialised once for the module; ``.exe``, ``.env``, ``.seconds``."""
    if win64.find_wine() is None:
        pytest.skip("no wine64 or wine (Debian: wine64): the Windows host cannot run")
    prefix = tmp_path_factory.mktemp("wineprefix")
    exe, seconds = win64.wine_prefix(prefix)
    print(f"\nwine prefix {prefix} initialised in {seconds:.1f} s")
    env = win64.wine_env(prefix, base={"PATH": "/usr/bin:/bin", "HOME": str(prefix.parent)})
    yield SimpleNamespace(exe=exe, env=env, seconds=seconds, prefix=prefix)
    server = win64._wineserver(exe)
    if server:
        subprocess.run([server, "-k"], env=env, capture_output=True, timeout=60)
    shutil.rmtree(prefix, ignore_errors=True)      # about 0.7 GB


@pytest.fixture(scope="module")
def windows_host(mingw, tmp_path_factory) -> Path:
    exe = tmp_path_factory.mktemp("winhost") / "host.exe"
    done = subprocess.run([*mingw, "-O2", "-std=c99", "-Wall", "-Wextra", "-pedantic",
                           "-Werror", "-o", str(exe), str(HOST_SOURCE)],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return exe


@pytest.fixture(scope="module")
def linux_host(tmp_path_factory) -> Path:
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if not cc:
        pytest.skip("no C compiler ($CC, gcc, cc) to build the Linux host")
    exe = tmp_path_factory.mktemp("linuxhost") / "host"
    done = subprocess.run([cc, "-O2", "-std=c99", "-o", str(exe), str(HOST_SOURCE), "-ldl"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return exe


def run_windows(wine, host: Path, args, timeout=600) -> subprocess.CompletedProcess:
    """The Windows ``host`` run under wine (its output through files: win64.run_to_files)."""
    return win64.run_to_files([wine.exe, str(host), *args], wine.env, timeout)


def run_linux(host: Path, args, timeout=600) -> subprocess.CompletedProcess:
    return subprocess.run([str(host), *args], env={"PATH": "/usr/bin:/bin"},
                          capture_output=True, text=True, timeout=timeout)


def values(stdout: str, columns: int) -> np.ndarray:
    """The host's ``%.17g`` lines as rows of ``columns`` values."""
    return np.array([float(line) for line in stdout.split()]).reshape(-1, columns)


def assert_close_to_range(got: np.ndarray, want: np.ndarray, names, rtol=1e-12, units=None):
    """Every column of ``got`` within ``rtol`` of that column's range in ``want``.

    With ``units`` (one per column), a column whose range is below ``rtol`` times the
    largest range of the columns of its unit is a quantity that is zero (or constant) up to
    rounding -- the roll angle of a symmetric run, about 1e-20 rad -- and is held to that
    largest range instead: its own "range" is rounding noise.
    """
    assert got.shape == want.shape, (got.shape, want.shape)
    spans = np.ptp(want, axis=0)
    for k, name in enumerate(names):
        span = float(spans[k])
        if units is not None:
            largest = max(float(spans[j]) for j in range(len(names)) if units[j] == units[k])
            if span < rtol * largest:
                span = largest
        span = span or max(abs(float(want[0, k])), 1.0)
        error = float(np.max(np.abs(got[:, k] - want[:, k])))
        assert error <= rtol * span, (name, error, span)


# ------------------------------------------------------------ the tool chain on lag.c
LAG_FUNCTIONS = sorted(re.findall(r"^EXPORT [\w ]+?\**(fmi[23]\w+)\(", LAG_SOURCE.read_text(),
                                  flags=re.MULTILINE))


@pytest.fixture(scope="module")
def lag_dir(mingw, tmp_path_factory) -> Path:
    """lag.c as an extracted FMU folder: binaries/{win64,x86_64-windows}/Lag.dll from
    win64.compile_dll, binaries/{linux64,x86_64-linux}/Lag.so from the system compiler."""
    root = tmp_path_factory.mktemp("lag")
    dll, status = win64.compile_dll([LAG_SOURCE], root / "binaries" / "win64" / "Lag.dll",
                                    warnings_are_errors=True)
    assert dll is not None, status
    (root / "binaries" / "x86_64-windows").mkdir()
    shutil.copy(dll, root / "binaries" / "x86_64-windows" / "Lag.dll")
    cc = os.environ.get("CC") or shutil.which("gcc") or shutil.which("cc")
    if cc:
        for folder in ("linux64", "x86_64-linux"):
            out = root / "binaries" / folder / "Lag.so"
            out.parent.mkdir()
            done = subprocess.run([cc, "-O3", "-std=c99", "-ffp-contract=off", "-fPIC",
                                   "-shared", "-o", str(out), str(LAG_SOURCE), "-lm"],
                                  capture_output=True, text=True, timeout=300)
            assert done.returncode == 0, done.stderr
    return root


def test_lag_declares_both_fmi_apis():
    assert len(LAG_FUNCTIONS) == 17 and LAG_FUNCTIONS[0] == "fmi2DoStep", LAG_FUNCTIONS


def test_dll_exports_exactly_the_fmi_functions(lag_dir):
    exports = win64.dll_exports(lag_dir / "binaries" / "win64" / "Lag.dll")
    assert exports == LAG_FUNCTIONS          # lag_new, of external linkage, is not exported


def test_dll_imports_only_windows_system_dlls(lag_dir):
    dll = lag_dir / "binaries" / "win64" / "Lag.dll"
    imports = win64.dll_imports(dll)
    assert imports and {name.lower() for name in imports} <= {"kernel32.dll", "msvcrt.dll"}, \
        imports
    assert win64.import_problems(dll) == []


def test_import_problems_name_a_dll_that_is_not_a_system_dll(mingw, lag_dir, tmp_path):
    """A DLL linked against Lag.dll (as pythonfmu's is against python3.dll) is refused."""
    source = tmp_path / "user.c"
    source.write_text("void *fmi2Instantiate(void);\n"
                      "void *fmi2InstantiateTwice(void) { return fmi2Instantiate(); }\n")
    dll = tmp_path / "User.dll"
    done = subprocess.run([*mingw, "-shared", "-o", str(dll), str(source),
                           str(lag_dir / "binaries" / "win64" / "Lag.dll")],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert "Lag.dll" in win64.dll_imports(dll)
    problems = win64.import_problems(dll)
    assert problems == ["User.dll imports Lag.dll, which is not a Windows system DLL"], problems


def test_without_the_cross_compiler_the_build_is_linux_only_said_once(monkeypatch, tmp_path,
                                                                      capsys):
    monkeypatch.setenv("PATH", str(tmp_path))             # no x86_64-w64-mingw32-gcc on it
    monkeypatch.delenv(win64.ENV, raising=False)
    monkeypatch.setattr(win64, "_WARNED", False)
    assert win64.find_cross_compiler() is None
    first = win64.compile_dll([LAG_SOURCE], tmp_path / "Lag.dll")
    second = win64.compile_dll([LAG_SOURCE], tmp_path / "Lag.dll")
    assert first == second == (None, f"off: {win64.NO_CROSS_COMPILER}")
    err = capsys.readouterr().err
    assert err.count("FMUs are Linux-only: install gcc-mingw-w64-x86-64") == 1, err
    assert not (tmp_path / "Lag.dll").exists()


def test_a_compile_error_names_the_source(mingw, tmp_path):
    bad = tmp_path / "bad.c"
    bad.write_text("int fmi2Broken(void) { return undeclared_name; }\n")
    with pytest.raises(RuntimeError, match=r"(?s)could not compile .*bad\.c.*undeclared_name"):
        win64.compile_dll([bad], tmp_path / "Bad.dll")


def lag_reference(n_steps: int) -> np.ndarray:
    """Rows (y_a, y_b) after each step: a decays (u = 0), b follows a's y held over a step."""
    decay = math.exp(-H / LAG_TAU)
    ya = yb = LAG_Y0
    rows = []
    for _ in range(n_steps):
        u = ya                                  # transferred at the step's start
        ya = 0.0 + (ya - 0.0) * decay
        yb = u + (yb - u) * decay
        rows.append((ya, yb))
    return np.array(rows)


def lag_plan(root: str) -> list[str]:
    """Instance a with FMI 2.0 and b with FMI 3.0 in one process; a.y -> b.u; print both y."""
    return ["-i", "a", root, "Lag", "lag", "-i3", "b", root, "Lag", "lag",
            "-l", "-c", "0", "1", "1", "0", "-p", "0", "1", "-p", "1", "1", "-s", "1"]


def test_windows_host_runs_lag_with_both_fmi_versions_under_wine(wine, windows_host, lag_dir,
                                                                  linux_host):
    n_steps = 2000
    start = time.perf_counter()
    done = run_windows(wine, windows_host,
                       ["unload", "2", str(n_steps), repr(H), *lag_plan(windows_path(lag_dir))])
    seconds = time.perf_counter() - start
    assert done.returncode == 0, done.stderr[-2000:]
    got = values(done.stdout, 2)
    assert got.shape == (2 * n_steps, 2)                 # run twice in one process (unload)
    np.testing.assert_array_equal(got[:n_steps], got[n_steps:])
    want = lag_reference(n_steps)
    assert_close_to_range(got[:n_steps], want, ["a.y", "b.y"])
    # the closed form of a: y = exp(-t / tau)
    t = H * np.arange(1, n_steps + 1)
    assert_close_to_range(got[:n_steps, :1], np.exp(-t / LAG_TAU)[:, None], ["a.y"], rtol=1e-9)
    print(f"\nlag under wine: {seconds:.2f} s for 2 x {n_steps} steps (wine start included)")
    if (lag_dir / "binaries" / "linux64" / "Lag.so").is_file():
        linux = run_linux(linux_host, ["unload", "1", str(n_steps), repr(H),
                                       *lag_plan(str(lag_dir))])
        assert linux.returncode == 0, linux.stderr[-2000:]
        assert_close_to_range(got[:n_steps], values(linux.stdout, 2), ["a.y", "b.y"])


@pytest.mark.slow                       # a wine start, 2-4 s
def test_windows_host_reports_a_missing_dll(wine, windows_host, tmp_path):
    done = run_windows(wine, windows_host, ["unload", "1", "1", repr(H), "-i", "a",
                                            windows_path(tmp_path), "Missing", "g"])
    assert done.returncode == 3, (done.returncode, done.stderr)
    assert "host: cannot load" in done.stderr and "Missing.dll" in done.stderr, done.stderr


# ------------------------------------------------------------ the native units' FMUs
STOP_TIME = 2.0
N_STEPS = 2000                 # STOP_TIME / H, H = dt of both FMUs
#: the binaries/ folders of each FMI version's FMUs: Linux, Windows
PLATFORMS = {"2": ("linux64", "win64"), "3": ("x86_64-linux", "x86_64-windows")}
#: the functions every FMU's library must export (FMI 2.0 / 3.0 co-simulation, the ones the
#: host calls), written here from the standards
REQUIRED = {
    "2": ["fmi2Instantiate", "fmi2FreeInstance", "fmi2SetupExperiment",
          "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
          "fmi2GetReal", "fmi2SetReal", "fmi2DoStep", "fmi2GetVersion",
          "fmi2GetTypesPlatform"],
    "3": ["fmi3InstantiateCoSimulation", "fmi3FreeInstance", "fmi3EnterInitializationMode",
          "fmi3ExitInitializationMode", "fmi3Terminate", "fmi3GetFloat64", "fmi3SetFloat64",
          "fmi3DoStep", "fmi3GetVersion"],
}


def _native_builder_missing() -> str | None:
    """Why the native units cannot be built here, or None."""
    import importlib.util

    if importlib.util.find_spec("vrcosim.fmus.native.build") is None:
        return "native units not built (no vrcosim.fmus.native.build: issue 22)"
    return None


@pytest.fixture(scope="module",
                params=["2", pytest.param("3", marks=pytest.mark.slow)], ids=["fmi2", "fmi3"])
def native(request, mingw, tmp_path_factory):
    """Both native FMUs of one FMI version, built by ``vrcosim build-fmus --backend native``;
    ``.fmi``, ``.paths`` {name: .fmu}, ``.dirs`` {name: extracted folder}, ``.message``."""
    why = _native_builder_missing()
    if why:
        pytest.skip(why)
    from fmpy import extract

    out = tmp_path_factory.mktemp(f"native{request.param}")
    done = subprocess.run([sys.executable, "-m", "vrcosim.apps.cli", "build-fmus", "--backend",
                           "native", "--fmi", request.param, "--out", str(out)],
                          capture_output=True, text=True, timeout=900)
    if done.returncode == 2 and "--backend" in done.stderr:
        pytest.skip(f"native units not built: {done.stderr.strip()[-300:]}")
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-3000:]
    paths = {name: out / f"{name}.fmu" for name in ("Vehicle", "Pavement")}
    dirs = {name.lower(): Path(extract(str(p), unzipdir=str(out / f"x_{name}")))
            for name, p in paths.items()}
    return SimpleNamespace(fmi=request.param, paths=paths, dirs=dirs,
                           message=done.stdout + done.stderr)


def _dll(native, name: str) -> Path:
    from fmpy import read_model_description

    md = read_model_description(str(native.paths[name]))
    return (native.dirs[name.lower()] / "binaries" / PLATFORMS[native.fmi][1]
            / f"{md.coSimulation.modelIdentifier}.dll")


@pytest.mark.parametrize("name", ["Vehicle", "Pavement"])
def test_each_native_fmu_holds_linux_and_windows_binaries(native, name):
    from fmpy import read_model_description, supported_platforms

    linux, windows = PLATFORMS[native.fmi]
    assert win64.platforms(native.paths[name]) == sorted([linux, windows])
    fmpy_says = supported_platforms(str(native.paths[name]))
    assert set(fmpy_says) == {"c-code", "linux64", "win64"}, fmpy_says   # fmpy's names
    # `fmpy info` (fmpy.dump) says the same
    import contextlib
    import io

    from fmpy import dump

    text = io.StringIO()
    with contextlib.redirect_stdout(text):
        dump(str(native.paths[name]))
    line = next(x for x in text.getvalue().splitlines() if x.strip().startswith("Platforms"))
    assert sorted(line.split(None, 1)[1].replace(" ", "").split(",")) == sorted(fmpy_says), line
    md = read_model_description(str(native.paths[name]))
    assert md.coSimulation.modelIdentifier == name
    assert md.fmiVersion.startswith(native.fmi)
    assert _dll(native, name).is_file()
    # the build says which platforms it wrote
    assert windows in native.message or "win64" in native.message, native.message


@pytest.mark.parametrize("name", ["Vehicle", "Pavement"])
def test_native_dlls_import_only_windows_system_dlls(native, name):
    dll = _dll(native, name)
    imports = win64.dll_imports(dll)
    assert not [i for i in imports if i.lower().startswith("python")], imports
    assert win64.import_problems(dll) == [], imports
    exports = win64.dll_exports(dll)
    missing = sorted(set(REQUIRED[native.fmi]) - set(exports))
    assert not missing, missing
    assert all(e.startswith(("fmi2", "fmi3")) for e in exports), exports
    print(f"\n{dll.name} (FMI {native.fmi}): {dll.stat().st_size} bytes, {len(exports)} exports, "
          f"imports {', '.join(imports)}")


@pytest.mark.parametrize("name", ["Vehicle", "Pavement"])
def test_native_fmus_validate_clean(native, name):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native.paths[name])) == []


def _native_plan(native, dir_of) -> tuple[list[str], list[str], list[str]]:
    """The host's instances (FMI version of the build), levels in dependency order, and
    every Real output of both units printed; ``(arguments, column names, their units)``."""
    from fmpy import read_model_description

    from test_native_host import _levels

    order = ["vehicle", "pavement"]
    flag = "-i3" if native.fmi == "3" else "-i"
    args, vrs, names, units, printed = [], {}, [], [], []
    for k, inst in enumerate(order):
        md = read_model_description(str(native.dirs[inst] / "modelDescription.xml"))
        vrs[inst] = {v.name: v.valueReference for v in md.modelVariables}
        token = md.guid if native.fmi == "2" else md.instantiationToken
        args += [flag, inst, dir_of(native.dirs[inst]), md.coSimulation.modelIdentifier, token]
        for v in md.modelVariables:
            if v.causality == "output" and v.type in ("Real", "Float64"):
                printed += ["-p", str(k), str(v.valueReference)]
                names.append(f"{inst}.{v.name}")
                units.append(v.declaredType.unit if v.declaredType is not None and not v.unit
                             else v.unit)
    for level in _levels():
        args.append("-l")
        for (src, src_var), (dst, dst_var) in level:
            args += ["-c", str(order.index(src)), str(vrs[src][src_var]),
                     str(order.index(dst)), str(vrs[dst][dst_var])]
    return args + printed + ["-s", "1"], names, units


@pytest.fixture(scope="module")
def native_runs(native, wine, windows_host, linux_host):
    """Both native FMUs for 2 s in the Linux host and, under wine, in the Windows host."""
    runs = {}
    for side, host, run, dir_of in (("linux", linux_host, run_linux, str),
                                    ("windows", windows_host,
                                     lambda h, a: run_windows(wine, h, a), windows_path)):
        plan, names, units = _native_plan(native, dir_of)
        start = time.perf_counter()
        done = run(host, ["unload", "1", str(N_STEPS), repr(H), *plan])
        seconds = time.perf_counter() - start
        assert done.returncode == 0, (side, done.returncode, done.stderr[-3000:])
        runs[side] = SimpleNamespace(values=values(done.stdout, len(names)), names=names,
                                     units=units, seconds=seconds, stderr=done.stderr)
    return runs


def test_wine_run_of_the_native_fmus_equals_the_linux_run(native, native_runs):
    linux, windows = native_runs["linux"], native_runs["windows"]
    assert linux.values.shape == (N_STEPS, len(linux.names)) and len(linux.names) >= 40
    assert_close_to_range(windows.values, linux.values, linux.names, units=linux.units)
    same = int(np.sum(np.all(windows.values == linux.values, axis=0)))
    print(f"\nFMI {native.fmi}: {same} of {len(linux.names)} columns bit-identical; "
          f"linux {linux.seconds:.2f} s, wine {windows.seconds:.2f} s for {N_STEPS} steps "
          "(process start included)")


DOCS = HERE.parent / "docs" / "fmus.md"


@pytest.mark.slow                       # a cross-compilation of each unit, 5-15 s
@pytest.mark.parametrize("name", ["Vehicle", "Pavement"])
def test_sources_rebuild_for_windows_with_the_documented_command(native, name, mingw, tmp_path):
    """docs/fmus.md's mingw-w64 command, run in the FMU's sources/: a DLL that exports the
    FMI functions (the FMI headers' dllexport, no .def file) and imports only system DLLs."""
    import shlex

    line = next(x for x in DOCS.read_text().splitlines()
                if x.startswith(f"{win64.TRIPLET}-gcc ") and "Vehicle.dll" in x)
    argv = shlex.split(line.replace("Vehicle.dll", f"{name}.dll"))
    sources = Path(shutil.copytree(native.dirs[name.lower()] / "sources", tmp_path / "sources"))
    argv = [*mingw, *argv[1:-1], *sorted(p.name for p in sources.glob("*.c"))]
    assert line.endswith("*.c")
    done = subprocess.run(argv, cwd=sources, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    dll = sources / f"{name}.dll"
    assert win64.import_problems(dll) == []
    exports = win64.dll_exports(dll)
    assert set(REQUIRED[native.fmi]) <= set(exports)
    assert all(e.startswith(f"fmi{native.fmi}") for e in exports), exports


@pytest.mark.slow                       # a Linux build of the vehicle unit, 5-20 s
def test_without_the_cross_compiler_the_native_fmu_is_linux_only(monkeypatch, tmp_path,
                                                                  capsys):
    why = _native_builder_missing()
    if why:
        pytest.skip(why)
    from vrcosim.fmus.native.build import build_native_fmu, main_build_native

    monkeypatch.setenv(win64.ENV, "off")
    monkeypatch.setattr(win64, "_WARNED", False)
    assert main_build_native(str(tmp_path), 2) == 0
    out, err = capsys.readouterr()
    assert err.count("FMUs are Linux-only: install gcc-mingw-w64-x86-64") == 1, err
    for name in ("Vehicle", "Pavement"):
        assert win64.platforms(tmp_path / f"{name}.fmu") == ["linux64"]
        assert f"{name}.fmu (platforms linux64 only; win64 needs gcc-mingw-w64" in out, out
    path = build_native_fmu("Vehicle", tmp_path / "again", 2)
    assert win64.platforms(path) == ["linux64"]
    assert "Linux-only" not in capsys.readouterr().err          # said once per process
