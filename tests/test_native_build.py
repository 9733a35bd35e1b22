"""The native FMUs as files (fmus/native/build.py): what the binary needs, what it exports,
its sources, its modelDescription against the python units', the checks of third-party
tools (fmpy validate, vrcosim check-fmu), the build command and the cache."""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from native_drive import compiler_or_skip, drive_native_vehicle

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the native binaries are built for linux x86-64 here")


@pytest.fixture(scope="module")
def native(session_fmus):
    return {fmi: session_fmus("native", fmi) for fmi in (2, 3)}      # the session's builds


@pytest.fixture(scope="module")
def python3_fmus(session_fmus):
    return session_fmus("python", 3)


FOLDER = {2: "linux64", 3: "x86_64-linux"}
#: the vrcosim command line in a fresh interpreter
VRCOSIM = [sys.executable, "-c", "import sys; from vrcosim.apps.cli import main; sys.exit(main())"]
CASES = [(fmi, unit) for fmi in (2, 3) for unit in ("Vehicle", "Pavement")]
IDS = [f"fmi{f}-{u}" for f, u in CASES]


def _extract(path, tmp_path) -> Path:
    folder = tmp_path / Path(path).stem
    with zipfile.ZipFile(path) as z:
        z.extractall(folder)
    return folder


@pytest.mark.parametrize("fmi,unit", CASES, ids=IDS)
def test_the_binary_needs_only_libc_and_libm_and_exports_only_fmi(native, fmi, unit, tmp_path):
    folder = _extract(native[fmi][unit], tmp_path)
    binary = folder / "binaries" / FOLDER[fmi] / f"{unit}.so"
    dynamic = subprocess.run(["readelf", "-d", str(binary)], capture_output=True, text=True,
                             check=True).stdout
    needed = set(re.findall(r"\(NEEDED\)\s+Shared library: \[([^\]]+)\]", dynamic))
    assert needed <= {"libc.so.6", "libm.so.6"}, needed
    ldd = subprocess.run(["ldd", str(binary)], capture_output=True, text=True).stdout
    assert "python" not in ldd.lower(), ldd
    symbols = subprocess.run(["nm", "-D", "--defined-only", str(binary)], capture_output=True,
                             text=True, check=True).stdout.split("\n")
    names = [line.split()[-1] for line in symbols if line.strip()]
    assert names and all(n.startswith(f"fmi{fmi}") for n in names), names
    with zipfile.ZipFile(native[fmi][unit]) as z:
        members = z.namelist()
    assert not [m for m in members if m.endswith((".py", ".pyc"))]
    assert f"binaries/{FOLDER[fmi]}/{unit}.so" in members


@pytest.mark.parametrize("fmi,unit", CASES, ids=IDS)
def test_the_sources_are_listed_and_c99_clean(native, fmi, unit, tmp_path):
    compiler_or_skip()
    folder = _extract(native[fmi][unit], tmp_path)
    sources = sorted(p.name for p in (folder / "sources").glob("*.c"))
    md = (folder / "modelDescription.xml").read_text()
    if fmi == 2:
        listed = sorted(re.findall(r'<File name="([^"]+)"', md))
    else:
        listed = sorted(re.findall(r'<SourceFile name="([^"]+)"',
                                   (folder / "sources" / "buildDescription.xml").read_text()))
    assert listed == sources and f"fmi{fmi}.c" in sources
    assert (folder / "sources" / "LICENSE.txt").is_file()       # the FMI headers' licence
    # strict C99 (no GNU extension without a fallback), warning-free; the one pedantic
    # remark allowed is POSIX's conversion of a data pointer to a function pointer (the
    # pavement kernel's optional dgemm, NULL in a native unit), which MSVC and mingw accept
    run = subprocess.run(["gcc", "-std=c99", "-Wpedantic", "-Wall", "-Wextra", "-O2",
                          "-fsyntax-only", "-I", str(folder / "sources"),
                          *(str(folder / "sources" / s) for s in sources)],
                         capture_output=True, text=True)
    assert run.returncode == 0, run.stderr[-3000:]
    warnings = [line for line in run.stderr.splitlines() if "warning:" in line]
    assert all("object pointer to function pointer" in w for w in warnings), warnings


def test_a_binary_rebuilt_from_sources_gives_the_same_results(native, tmp_path):
    compiler_or_skip()
    path = native[2]["Vehicle"]
    folder = _extract(path, tmp_path)
    binary = folder / "binaries" / "linux64" / "Vehicle.so"
    binary.unlink()
    sources = sorted((folder / "sources").glob("*.c"))
    run = subprocess.run(["gcc", "-shared", "-fPIC", "-O3", "-std=c99", "-ffp-contract=off",
                          "-fvisibility=hidden", "-I", str(folder / "sources"), "-o", str(binary),
                          *map(str, sources), "-lm"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    rebuilt = tmp_path / "rebuilt.fmu"
    with zipfile.ZipFile(rebuilt, "w") as z:
        for p in folder.rglob("*"):
            if p.is_file():
                z.write(p, p.relative_to(folder).as_posix())
    params = {"roughness": "iso8608", "seed": 5}
    np.testing.assert_array_equal(drive_native_vehicle(rebuilt, params, 100),
                                  drive_native_vehicle(path, params, 100))


def _variables(path):
    from fmpy import read_model_description

    md = read_model_description(str(path))
    return md, {v.name: v for v in md.modelVariables}


def _start(v):
    if v.start is None:
        return None
    if v.type in ("Real", "Float64"):
        return float(v.start)
    return str(v.start).lower() if v.type == "Boolean" else str(v.start)


@pytest.mark.parametrize("fmi,unit", CASES, ids=IDS)
def test_the_model_description_is_the_python_units(native, fmu_paths, python3_fmus, fmi, unit):
    python = (fmu_paths if fmi == 2 else python3_fmus)[unit]
    md_n, native_vars = _variables(native[fmi][unit])
    md_p, python_vars = _variables(python)
    assert list(native_vars) == list(python_vars)
    for name, p in python_vars.items():
        n = native_vars[name]
        for attribute in ("valueReference", "causality", "variability", "initial", "type",
                          "unit", "description"):
            assert getattr(n, attribute) == getattr(p, attribute), (name, attribute)
        assert _start(n) == _start(p), (name, n.start, p.start)
        assert getattr(n, "min", None) == getattr(p, "min", None), name
        assert getattr(n, "max", None) == getattr(p, "max", None), name

    def deps(md):
        return [(u.variable.name, sorted(d.name for d in (u.dependencies or [])))
                for u in md.outputs]

    assert deps(md_n) == deps(md_p)
    assert [u.variable.name for u in md_n.initialUnknowns] == \
        [u.variable.name for u in md_p.initialUnknowns]
    for flag in ("canGetAndSetFMUstate", "canSerializeFMUstate", "canHandleVariableCommunicationStepSize"):
        assert getattr(md_n.coSimulation, flag) is True, flag
    assert md_n.defaultExperiment.stepSize == md_p.defaultExperiment.stepSize
    assert [u.name for u in md_n.unitDefinitions] == [u.name for u in md_p.unitDefinitions]
    assert md_n.generationTool.startswith("vrcosim native")


@pytest.mark.parametrize("fmi,unit", CASES, ids=IDS)
def test_fmpy_validate_is_clean(native, fmi, unit):
    from fmpy.validation import validate_fmu

    assert validate_fmu(str(native[fmi][unit])) == []


@pytest.mark.parametrize("fmi,unit", CASES, ids=IDS)
def test_check_fmu_passes_12_of_12(native, fmi, unit):
    from vrcosim.apps.check import check_fmu

    results = check_fmu(native[fmi][unit], unit.lower())
    assert len(results) == 12
    assert [r for r in results if r.status != "pass"] == []


def test_the_build_command_names_a_unit_it_cannot_build(tmp_path, monkeypatch, capsys):
    from vrcosim.fmus.native import build as native_build

    copy = tmp_path / "native"
    shutil.copytree(native_build.HERE, copy, ignore=shutil.ignore_patterns("pavement_unit.*"))
    monkeypatch.setattr(native_build, "HERE", copy)
    monkeypatch.setattr(native_build, "INCLUDE", copy / "include")
    status = native_build.main_build_native(str(tmp_path / "out"), 2)
    err = capsys.readouterr().err
    assert status == 1
    assert "Pavement.fmu not built: the native pavement unit is not in this installation" in err
    assert "pavement_unit.c" in err and "--backend python" in err
    assert (tmp_path / "out" / "Vehicle.fmu").is_file()          # the other one is built


def test_the_cli_builds_native_fmus_and_the_cache_keys_the_backend(tmp_path):
    compiler_or_skip()
    from vrcosim import fmu_cache

    # linux64 only (tests/conftest.py): the win64 binaries of this command are
    # tests/test_native_win64.py's
    run = subprocess.run([*VRCOSIM, "build-fmus", "--backend", "native",
                          "--fmi", "3", "--axles", "3", "--out", str(tmp_path / "cli")],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    from fmpy import read_model_description

    md = read_model_description(str(tmp_path / "cli" / "Vehicle.fmu"))
    assert md.fmiVersion == "3.0" and "w[6]" in {v.name for v in md.modelVariables}
    # the session's cache (tests/conftest.py): built here, or already by another test
    # (tests/test_native_system.py's vrcosim run), and not built again
    first = fmu_cache.fmu_paths(backend="native")
    stamp = {k: p.stat().st_mtime_ns for k, p in first.items()}
    again = fmu_cache.native_fmu_paths()
    assert again == first and {k: p.stat().st_mtime_ns for k, p in again.items()} == stamp
    from vrcosim.fmus import kernel

    assert first["Vehicle"].parent.name.startswith(f"native-fmi2-{kernel.variant()}-")
    with pytest.raises(ValueError, match="`backend` must be one of 'auto', 'python', 'native'"):
        fmu_cache.fmu_paths(backend="rust")
