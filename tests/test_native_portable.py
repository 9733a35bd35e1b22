"""The native units' C sources build with any C99 compiler (issue 25), and their portable
fallbacks compute the bits of the GNU C build.

A tool that rebuilds an FMU from its ``sources/`` may have a C99 compiler without GCC's
extensions (MSVC's ``cl``: no vector types, no ``always_inline``, no variable-length
arrays, no C99 complex type). With ``__GNUC__`` undefined, or ``-DVRCOSIM_PORTABLE_C``,
the sources take plain C99 fallbacks (fmus/kernel/pavement_kernel.c's scalar product loops,
pavement_outputs.c's fixed tiles, fmus/native/pavement_complex.h's struct complex). Here:

- both FMUs' ``sources/`` compile with ``gcc -std=c99 -pedantic-errors -Werror=vla -Wall
  -Wextra -Werror -DVRCOSIM_PORTABLE_C``, and as a compiler that is not GNU C sees them
  (preprocessed with ``__GNUC__`` undefined) their own lines hold no GNU keyword;
- Debian's ``tcc`` (Tiny C Compiler, which does not define ``__GNUC__``; the tests that
  need it skip with the reason when it is absent, ``.ci/run`` installs it) compiles them;
- the native Pavement unit (fmus/native/pavement.py's in-process library) built with the
  fallbacks (gcc ``-DVRCOSIM_PORTABLE_C``, and tcc) gives the GNU build's bits, every
  output at every step, in configurations that reach every fallback: the product loops
  ("full", "self", midpoint, patch), the output tiles, the complex arithmetic of the static
  correction (corrected, corrected_moving, near the plate's end: the images) and the creep;
- the repository's C host (tests/native/host.c) runs both native FMUs rebuilt from
  ``sources/`` by tcc: bit for bit the FMUs as built (GCC).

Why bit for bit: the fallbacks do, element by element, the same IEEE double operations in
the same order as the GNU code (each product element sum_k left * right from 0.0; complex
operations as GCC expands them and libgcc's __divdc3 divides, for the finite operands of
ordinary size that occur); both compilers do double arithmetic in SSE2 on x86-64 without
fused multiply-adds (gcc: -ffp-contract=off, the baseline flags; tcc never fuses), long
double in the x87's 64-bit mantissa, and call the same libm (glibc's exp, sin, cos, hypot).
What is *not* bit for bit: MSVC's ``long double`` is ``double``, so its creep fit's QR
factorisation runs in double; ``-DPAV_QR_DOUBLE`` does that here and stays within 1e-12
of each output's range (measured below). MSVC's own libm (the UCRT) rounds its functions
as it does, as mingw-w64's do (tests/test_native_win64.py).
"""
from __future__ import annotations

import re
import shutil
import subprocess
import sys
import zipfile
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from vrcosim.fmus import kernel
from vrcosim.fmus.native.pavement import NativePavement, compile_library

pytestmark = pytest.mark.skipif(
    not (sys.platform.startswith("linux") and shutil.which("gcc")),
    reason="the portable builds are compared with gcc's on Linux")

TCC = shutil.which("tcc")
needs_tcc = pytest.mark.skipif(TCC is None, reason="no tcc (Debian: apt-get install tcc): "
                                                    "no non-GNU C99 compiler to build with")
#: gcc as a strict C99 compiler with the portable fallbacks forced
PORTABLE = ("-DVRCOSIM_PORTABLE_C", "-std=c99", "-pedantic-errors", "-Werror=vla", "-Werror")
#: the kernel library's baseline flags (no -march, -ffp-contract=off): what the FMUs use
BASELINE = tuple(f for f in kernel.VARIANTS["baseline"] if f not in ("-shared", "-fPIC"))
#: GNU C keywords and pragmas that a plain C99 compiler does not know (gcc's expansions of
#: the standard macros offsetof and va_* are its own business)
GNU_ONLY = re.compile(r"\b(__attribute__|__builtin_(?!offsetof\b|va_)\w+|__extension__|"
                      r"typeof|__typeof__|alloca|_Complex|__complex__|__asm__|__label__|"
                      r"__auto_type|vector_size)\b|#\s*pragma\s+GCC")
N_LOADS = 4


# ------------------------------------------------------------ the FMUs' sources
def _build_fmus(tmp_path_factory, fmi: int) -> dict:
    """Both native FMUs of FMI version ``fmi``, Linux only, extracted: ``{unit: folder}``."""
    from vrcosim.fmus.native import win64
    from vrcosim.fmus.native.build import build_native_fmus

    out = tmp_path_factory.mktemp(f"portable_fmus{fmi}")
    with pytest.MonkeyPatch.context() as mp:     # Linux-only in the session (conftest.py)
        mp.setattr(win64, "_WARNED", True)
        paths = build_native_fmus(out, fmi=fmi)
    dirs = {}
    for unit, path in paths.items():
        folder = out / unit.lower()
        with zipfile.ZipFile(path) as z:
            z.extractall(folder)
        dirs[unit.lower()] = folder
    return dirs


@pytest.fixture(scope="module")
def fmus(tmp_path_factory):
    """Both native FMUs (FMI 2.0), Linux only, extracted: ``{unit: folder}``."""
    return _build_fmus(tmp_path_factory, 2)


def _compile(cc, flags, sources: Path, out: Path) -> subprocess.CompletedProcess:
    """``cc flags -shared -fPIC -o out *.c -lm`` in ``sources`` (a tool's rebuild)."""
    files = sorted(p.name for p in sources.glob("*.c"))
    return subprocess.run([cc, *flags, "-shared", "-fPIC", "-o", str(out), *files, "-lm"],
                          cwd=sources, capture_output=True, text=True, timeout=600)


@pytest.mark.parametrize("unit", ["vehicle", "pavement"])
def test_sources_compile_as_strict_c99_without_gnu_extensions(fmus, unit):
    sources = fmus[unit] / "sources"
    done = subprocess.run(["gcc", *PORTABLE, "-Wall", "-Wextra", "-fsyntax-only",
                           *sorted(p.name for p in sources.glob("*.c"))],
                          cwd=sources, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr[-3000:]
    assert done.stderr == "", done.stderr[-3000:]


def _own_lines(preprocessed: str, own: set[str]) -> list[tuple[str, str]]:
    """(file, line) of the preprocessed text that come from the files named in ``own``
    (after the preprocessor's line markers), not from the system headers."""
    lines, current = [], None
    for line in preprocessed.splitlines():
        marker = re.match(r'#\s*\d+\s+"([^"]+)"', line)
        if marker:
            current = Path(marker.group(1)).name
        elif current in own and line.strip():
            lines.append((current, line))
    return lines


@pytest.mark.parametrize("unit", ["vehicle", "pavement"])
def test_a_compiler_without_gnu_c_sees_no_gnu_keyword(fmus, unit):
    """Preprocessed as a compiler that is not GNU C sees them (gcc -E with __GNUC__
    undefined), the sources' own lines hold no GNU keyword: every extension is behind a
    guard. The check finds one when the guard is gone (the vector path forced in)."""
    sources = fmus[unit] / "sources"
    own = {p.name for p in sources.iterdir()}

    def offenders(*defines):
        found = []
        for source in sorted(sources.glob("*.c")):
            done = subprocess.run(["gcc", "-E", "-std=c99", "-U__GNUC__", *defines,
                                   source.name], cwd=sources, capture_output=True, text=True,
                                  timeout=120)
            assert done.returncode == 0, done.stderr[-2000:]
            found += [(f, line.strip()) for f, line in _own_lines(done.stdout, own)
                      if GNU_ONLY.search(line)]
        return found

    assert offenders() == []
    if unit == "pavement":   # the same check with the vector path let in finds it
        found = offenders("-D__GNUC__=12")
        assert any("vector_size" in line for _, line in found), found[:5]


@needs_tcc
@pytest.mark.parametrize("unit", ["vehicle", "pavement"])
def test_tcc_compiles_the_sources(fmus, unit, tmp_path):
    done = _compile(TCC, ("-Wall",), fmus[unit] / "sources", tmp_path / "unit.so")
    assert done.returncode == 0, done.stderr[-3000:]
    assert "warning" not in done.stderr, done.stderr[-3000:]


# ------------------------------------------------------------ the pavement unit in process
#: name -> (PavementParams fields, x0 m, speed m/s, steps): every fallback is reached
CASES = {
    "full": ({}, 100.0, 20.0, 60),
    "self-midpoint-patch": ({"modal_coupling": "self", "internal_hold": "midpoint",
                             "patch_length": 0.3, "patch_width": 0.25}, 100.0, 20.0, 60),
    "7x5-full-midpoint": ({"NM": 7, "NN": 5, "internal_hold": "midpoint", "beta5": 3.0},
                          100.0, 20.0, 60),
    "corrected-creep": ({"local_response": "corrected"}, 100.0, 20.0, 25),
    "corrected_moving-patch": ({"local_response": "corrected_moving", "patch_length": 0.3},
                               100.0, 20.0, 10),
    # standing within the image distance of the plate's end: one evaluation with images
    "near-the-end": ({"local_response": "corrected"}, 4.0, 0.0, 5),
}


def _drive(library: Path) -> dict:
    """Every output of the unit at every step of every case: ``{(case, output): array}``."""
    from test_native_pavement import _drive_native
    from vrcosim.fmus.pavement.model import PavementParams

    record = {}
    for case, (config, x0, speed, steps) in CASES.items():
        params = PavementParams(**config)
        unit = NativePavement(library, N_LOADS)
        assert unit.setup(params) == 0, (case, unit.messages)
        for name, values in _drive_native(unit, params, steps, x0, speed).items():
            record[case, name] = values
    return record


@pytest.fixture(scope="module")
def gnu_run(tmp_path_factory):
    """The GNU C build (vector extensions, C99 complex) with the FMUs' baseline flags."""
    library = compile_library(tmp_path_factory.mktemp("gnu"), N_LOADS, flags=BASELINE,
                              cc="gcc")
    return _drive(library)


def _assert_same_bits(got: dict, want: dict) -> None:
    assert got.keys() == want.keys()
    for key, values in want.items():
        np.testing.assert_array_equal(got[key], values, err_msg=str(key))


@needs_tcc
def test_tcc_build_of_the_pavement_unit_has_the_gnu_builds_bits(gnu_run, tmp_path):
    library = compile_library(tmp_path, N_LOADS, flags=(), cc=TCC)
    _assert_same_bits(_drive(library), gnu_run)


@pytest.mark.slow                       # a gcc -O3 build of the unit, 5-25 s
def test_gcc_build_with_the_portable_fallbacks_has_the_gnu_builds_bits(gnu_run, tmp_path):
    library = compile_library(tmp_path, N_LOADS, flags=BASELINE, cc="gcc", extra=PORTABLE)
    _assert_same_bits(_drive(library), gnu_run)


@pytest.mark.slow                       # two gcc -O3 builds of the unit
@pytest.mark.parametrize("tile", [20, 8], ids=["blocks of 2 points", "element by element"])
def test_output_tiles_change_no_bit(gnu_run, tmp_path, tile):
    """PAV_OUT_TILE = 20 doubles: the 4 loads' products in blocks of 2 points (10 x 10
    modes); 8: fewer doubles than modes, the sums element by element without a buffer."""
    library = compile_library(tmp_path, N_LOADS, flags=BASELINE, cc="gcc",
                              extra=(f"-DPAV_OUT_TILE={tile}",))
    _assert_same_bits(_drive(library), gnu_run)


@pytest.mark.slow                       # a gcc -O3 build of the unit
def test_creep_fit_in_double_as_msvc_stays_within_1e_12_of_range(gnu_run, tmp_path):
    """MSVC's long double is double: its creep fit's QR factorisation runs in double
    (-DPAV_QR_DOUBLE here). The outputs move by rounding only: within 1e-12 of each
    output's range; the modal cases (no creep fit) keep every bit."""
    library = compile_library(tmp_path, N_LOADS, flags=BASELINE, cc="gcc",
                              extra=(*PORTABLE, "-DPAV_QR_DOUBLE"))
    got = _drive(library)
    worst = 0.0
    for (case, name), want in gnu_run.items():
        if CASES[case][0].get("local_response", "modal") == "modal":   # no creep fit
            np.testing.assert_array_equal(got[case, name], want, err_msg=f"{case} {name}")
            continue
        span = float(np.ptp(want))
        assert span > 0, (case, name)
        error = float(np.max(np.abs(got[case, name] - want)))
        assert error <= 1e-12 * span, (case, name, error, span)
        worst = max(worst, error / span)
    print(f"\ncreep fit in double: largest difference {worst:.1e} of an output's range")


# ------------------------------------------------------------ the C host, tcc's FMUs
@pytest.fixture(scope="module")
def linux_host(tmp_path_factory) -> Path:
    exe = tmp_path_factory.mktemp("host") / "host"
    done = subprocess.run(["gcc", "-O2", "-std=c99", "-o", str(exe),
                           str(Path(__file__).parent / "native" / "host.c"), "-ldl"],
                          capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    return exe


def _host_run(host: Path, dirs: dict, n_steps: int, fmi: int) -> tuple[np.ndarray, list[str]]:
    from test_native_win64 import H, _native_plan, run_linux, values

    plan, names, _ = _native_plan(SimpleNamespace(fmi=str(fmi), dirs=dirs), str)
    done = run_linux(host, ["unload", "1", str(n_steps), repr(H), *plan])
    assert done.returncode == 0, done.stderr[-3000:]
    return values(done.stdout, len(names)), names


def _host_comparison(dirs: dict, fmi: int, host: Path, tmp_path: Path) -> None:
    from vrcosim.fmus.native.build import PLATFORM_FOLDER

    n_steps = 500
    rebuilt = {}
    for unit, folder in dirs.items():
        copy = Path(shutil.copytree(folder, tmp_path / unit))
        target = copy / "binaries" / PLATFORM_FOLDER[fmi] / f"{unit.capitalize()}.so"
        target.unlink()
        done = _compile(TCC, (), copy / "sources", target)
        assert done.returncode == 0, done.stderr[-3000:]
        rebuilt[unit] = copy
    want, names = _host_run(host, dirs, n_steps, fmi)
    got, _ = _host_run(host, rebuilt, n_steps, fmi)
    assert want.shape == (n_steps, len(names)) and len(names) >= 40
    assert np.ptp(want, axis=0).max() > 0
    for k, name in enumerate(names):
        np.testing.assert_array_equal(got[:, k], want[:, k], err_msg=name)


@needs_tcc
def test_c_host_runs_both_fmus_rebuilt_by_tcc_bit_for_bit(fmus, linux_host, tmp_path):
    """Both FMUs' binaries rebuilt from their sources/ by tcc (`tcc -shared -fPIC -o
    binaries/linux64/<id>.so sources/*.c -lm`), run for 0.5 s by the C host: every Real
    output at every step as the GCC-built FMUs'."""
    _host_comparison(fmus, 2, linux_host, tmp_path)


@needs_tcc
@pytest.mark.slow                       # two gcc builds of the FMI 3.0 FMUs
def test_c_host_runs_both_fmi3_fmus_rebuilt_by_tcc_bit_for_bit(tmp_path_factory, linux_host,
                                                                tmp_path):
    """The same for FMI 3.0 (fmi3.c, binaries/x86_64-linux)."""
    _host_comparison(_build_fmus(tmp_path_factory, 3), 3, linux_host, tmp_path)
