"""The vehicle kernel, its C set-up and the native Vehicle unit under AddressSanitizer and
UndefinedBehaviorSanitizer: tests/native/veh_driver.c sets up (veh_planar_setup, the static
loads, the stiffness and its eigenvalue), steps and reads the 3-D truck, the planar truck,
a planar 6-axle truck and the articulated tractor-semitrailer, and runs the set-up's
refusals, every array a heap block of its exact size; tests/native/veh_unit_driver.c does
the same through the native unit built for 5 axles (the preset, with the random road,
static loads and lift-off; planar; 3-D), with its state and refusals. Any report aborts
them (-fno-sanitize-recover)."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from vrcosim.fmus import kernel

DRIVER = Path(__file__).parent / "native" / "veh_driver.c"
UNIT_DRIVER = Path(__file__).parent / "native" / "veh_unit_driver.c"
KERNEL = Path(kernel.__file__).resolve().parent
CC = os.environ.get("CC") or shutil.which("gcc")
SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all",
            "-fno-omit-frame-pointer", "-g")
NAMES = ("3-D truck", "planar truck", "planar six axles", "tractor-semitrailer")

#: the quick test's flags: unoptimised (every access as written is checked; a third faster to
#: build than -O1); the slow test adds the kernel library's -O3 and ISA
QUICK_FLAGS = ("-O0", "-ffp-contract=off")

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler ($CC, gcc)")


def _build_and_run(folder: Path, flags, unit: bool = False) -> subprocess.CompletedProcess:
    exe = folder / "veh_driver"
    sources = [KERNEL / "vehicle_kernel.c", KERNEL / "vehicle_setup.c"]
    includes = [KERNEL]
    if unit:
        from vrcosim.fmus.native.generate import vars_header

        native = KERNEL.parent / "native"
        (folder / "Vehicle_vars.h").write_text(vars_header("Vehicle", axles=5))
        sources = [UNIT_DRIVER, native / "vehicle_unit.c", native / "unit.c", *sources]
        includes = [folder, native, *includes]
    else:
        sources = [DRIVER, *sources]
    build = subprocess.run([CC, "-std=c99", *flags, *SANITIZE, "-Wall", "-Wextra", "-Werror",
                            *(f"-I{path}" for path in includes), "-o", str(exe),
                            *map(str, sources), "-lm"], capture_output=True, text=True)
    if build.returncode != 0 and "sanitizer" in build.stderr and "cannot find" in build.stderr:
        pytest.skip(f"the compiler has no sanitizer runtime: {build.stderr.strip()[-200:]}")
    assert build.returncode == 0, build.stderr
    env = {"PATH": "/usr/bin:/bin", "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
           "UBSAN_OPTIONS": "print_stacktrace=1"}
    return subprocess.run([str(exe)], capture_output=True, text=True, env=env, timeout=300)


def test_the_vehicle_kernel_runs_clean_under_asan_and_ubsan(tmp_path):
    run = _build_and_run(tmp_path, QUICK_FLAGS)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stderr == "", run.stderr          # no sanitizer report
    assert run.stdout.splitlines() == [f"{name}, ok" for name in NAMES], run.stdout


@pytest.mark.slow
def test_the_vehicle_kernel_with_the_library_flags_runs_clean_under_the_sanitizers(tmp_path):
    """The optimisation and ISA of the kernel library (-O3, the avx2 variant's vector
    extensions where this CPU has them)."""
    flags = [f for f in kernel.VARIANTS[kernel.variant()] if f not in ("-shared", "-fPIC",
                                                                       "-std=c99")]
    run = _build_and_run(tmp_path, flags)
    assert run.returncode == 0 and run.stderr == "", run.stdout + run.stderr
    assert run.stdout.splitlines() == [f"{name}, ok" for name in NAMES], run.stdout


def test_the_native_vehicle_unit_of_5_axles_runs_clean_under_asan_and_ubsan(tmp_path):
    run = _build_and_run(tmp_path, QUICK_FLAGS, unit=True)
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stderr == "", run.stderr          # no sanitizer report
    lines = run.stdout.splitlines()
    assert len(lines) == 5 and all(line.endswith(", ok") for line in lines), run.stdout
    assert lines[0].startswith("tractor-semitrailer:") and lines[-1].startswith("invalid")
