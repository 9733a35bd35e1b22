"""The native Pavement unit under AddressSanitizer and UndefinedBehaviorSanitizer:
tests/native/pav_driver.c sets up, steps, reads, saves and loads the unit in several
configurations and runs its refusals; any report aborts it (-fno-sanitize-recover)."""
from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from vrcosim.fmus import kernel
from vrcosim.fmus.native.generate import vars_header
from vrcosim.fmus.native.pavement import INCLUDES, SOURCES

DRIVER = Path(__file__).parent / "native" / "pav_driver.c"
CC = os.environ.get("CC") or shutil.which("gcc")
SANITIZE = ("-fsanitize=address,undefined", "-fno-sanitize-recover=all",
            "-fno-omit-frame-pointer", "-g")

#: the quick test's flags: unoptimised (every access as written is checked; a third faster to
#: build than -O1); the slow test adds the kernel library's -O3 and ISA
QUICK_FLAGS = ("-O0", "-ffp-contract=off")

pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler ($CC, gcc)")


def _build_and_run(folder: Path, n_loads: int, flags) -> subprocess.CompletedProcess:
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "Pavement_vars.h").write_text(vars_header("Pavement", loads=n_loads))
    exe = folder / "pav_driver"
    build = subprocess.run([CC, "-std=c99", *flags, *SANITIZE, "-Wall", "-Wextra", "-Werror",
                            f"-I{folder}", *(f"-I{path}" for path in INCLUDES), "-o", str(exe),
                            str(DRIVER), *map(str, SOURCES), "-lm"],
                           capture_output=True, text=True)
    if build.returncode != 0 and "sanitizer" in build.stderr and "cannot find" in build.stderr:
        pytest.skip(f"the compiler has no sanitizer runtime: {build.stderr.strip()[-200:]}")
    assert build.returncode == 0, build.stderr
    env = {"PATH": "/usr/bin:/bin", "ASAN_OPTIONS": "detect_leaks=1:abort_on_error=0",
           "UBSAN_OPTIONS": "print_stacktrace=1"}
    return subprocess.run([str(exe)], capture_output=True, text=True, env=env, timeout=300)


def _check(run: subprocess.CompletedProcess) -> None:
    assert run.returncode == 0, run.stdout + run.stderr
    assert run.stderr == "", run.stderr          # no sanitizer report
    lines = run.stdout.splitlines()
    assert len(lines) == 13 and all(line.endswith(", ok") for line in lines), run.stdout


def test_the_unit_runs_clean_under_asan_and_ubsan(tmp_path):
    _check(_build_and_run(tmp_path, 4, QUICK_FLAGS))


@pytest.mark.slow
def test_the_unit_with_the_kernels_flags_runs_clean_under_the_sanitizers(tmp_path):
    """The optimisation and ISA of the kernel library (vector extensions, -O3), one and six
    loads."""
    flags = [f for f in kernel.VARIANTS[kernel.variant()] if f not in ("-shared", "-fPIC",
                                                                       "-std=c99")]
    for n_loads in (1, 6):
        _check(_build_and_run(tmp_path / str(n_loads), n_loads, flags))
