"""Windows (win64) binaries of the native units: cross-compiled with mingw-w64, run under wine.

The native units' C sources (C99, libc and libm only) compile unchanged for 64-bit Windows.
This module finds the cross-compiler (``$VRCOSIM_MINGW_CC``, else ``x86_64-w64-mingw32-gcc``,
Debian's ``gcc-mingw-w64-x86-64``), compiles a list of sources into one DLL that

- is statically linked against the GCC runtime (``-static-libgcc``, and ``-static`` so that
  no ``libwinpthread-1.dll`` or ``libgcc_s_seh-1.dll`` is ever imported),
- exports only the ``fmi2*`` / ``fmi3*`` functions (a ``.def`` file written from the
  objects' defined symbols; nothing else of the units leaks into the export table),
- imports only Windows system DLLs (``KERNEL32.dll``, ``msvcrt.dll``, ``api-ms-win-crt-*``,
  :data:`SYSTEM_DLLS`): :func:`import_problems` says otherwise, and :func:`compile_dll`
  refuses such a DLL;

and reads a DLL's imports and exports (``x86_64-w64-mingw32-objdump -p``).

The native builder (:mod:`.build`) makes one call, :func:`write_windows_binary`, which
writes ``binaries/win64/<id>.dll`` (FMI 3.0: ``binaries/x86_64-windows``) into the FMU with
the Linux build's flags (:func:`windows_flags`); :func:`platforms` and
:func:`platforms_text` say which platforms an FMU holds. Without the cross-compiler (or
with ``VRCOSIM_MINGW_CC=off``) :func:`compile_dll` returns None and the build says once
(:data:`NO_CROSS_COMPILER`) that the FMUs are Linux-only.

:func:`find_wine`, :func:`wine_prefix` and :func:`run_to_files` are what the tests use to
run a Windows host under wine (``tests/test_native_win64.py``).
"""
from __future__ import annotations

import datetime
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from ..compiler import first_on_path, identity_of
from .errors import NativeBuildError
from ..objects import CompileError, compile_objects

__all__ = ["TRIPLET", "ENV", "FLAGS", "LINK_FLAGS", "EXPORT_PREFIXES", "SYSTEM_DLLS",
           "NO_CROSS_COMPILER", "FMI2_PLATFORM", "FMI3_PLATFORM", "find_cross_compiler",
           "cross_compiler_identity", "objdump", "dll_imports", "dll_exports",
           "import_problems", "compile_dll", "binaries_folder", "windows_flags",
           "write_windows_binary",
           "platforms", "platforms_text", "find_wine", "wine_prefix", "wine_env",
           "run_to_files"]

TRIPLET = "x86_64-w64-mingw32"
#: environment variable naming the cross-compiler command (may hold arguments)
ENV = "VRCOSIM_MINGW_CC"
#: the binaries/ folder of each FMI version for this platform
FMI2_PLATFORM = "win64"
FMI3_PLATFORM = "x86_64-windows"
#: compile flags: those of the Linux units and kernel (fmus/kernel FLAGS without -fPIC,
#: which means nothing for PE) -- SSE2 arithmetic, no fused multiply-add
FLAGS = ("-O3", "-std=c99", "-ffp-contract=off", "-Wall", "-Wextra")
#: link flags: a DLL with the GCC runtime inside (no libgcc_s_seh-1.dll, no
#: libwinpthread-1.dll), dead sections dropped, no symbol table (-s: the exports stay)
LINK_FLAGS = ("-shared", "-static-libgcc", "-static", "-Wl,--gc-sections", "-s")
#: a DLL of a unit exports the functions whose names start with one of these, no other
EXPORT_PREFIXES = ("fmi2", "fmi3")
#: the DLLs a unit's DLL may import (case-insensitive): the Windows system and its C runtimes
SYSTEM_DLLS = re.compile(r"^(kernel32|msvcrt|ucrtbase|ntdll|user32|advapi32|"
                         r"api-ms-win-crt-[a-z0-9-]+|api-ms-win-core-[a-z0-9-]+)\.dll$",
                         re.IGNORECASE)
NO_CROSS_COMPILER = ("FMUs are Linux-only: install gcc-mingw-w64-x86-64 "
                     f"(no {TRIPLET}-gcc on PATH or in ${ENV}) to add win64 binaries")

_WARNED = False


# ------------------------------------------------------------ the cross-compiler
def find_cross_compiler() -> list[str] | None:
    """The cross-compiler command: ``$VRCOSIM_MINGW_CC`` if set, else
    ``x86_64-w64-mingw32-gcc`` on PATH; None if neither, or if ``$VRCOSIM_MINGW_CC`` is
    ``off`` (Linux-only FMUs on purpose)."""
    value = os.environ.get(ENV, "").strip()
    if value.lower() in ("off", "none"):
        return None
    candidates = [shlex.split(value)] if value else []
    return first_on_path(candidates + [[f"{TRIPLET}-gcc"]])


def cross_compiler_identity() -> str:
    """The cross-compiler's path and version line, or ``"none"`` (a cache key of a build)."""
    return identity_of(find_cross_compiler())


def _tool(cc: list[str] | None, name: str) -> str | None:
    """The binutils program ``name`` (objdump, nm) next to the cross-compiler, or on PATH."""
    if cc is not None:
        exe = Path(cc[0])
        found = re.match(r"^(.*-)gcc(-[\w.-]*)?$", exe.name)   # x86_64-w64-mingw32-gcc-12-win32
        beside = exe.with_name(f"{found.group(1) if found else TRIPLET + '-'}{name}")
        if beside.is_file():
            return str(beside)
    return shutil.which(f"{TRIPLET}-{name}") or shutil.which(name)


def _warn_once(message: str) -> None:
    global _WARNED
    if not _WARNED:
        _WARNED = True
        print(f"vrcosim build-fmus: {message}", file=sys.stderr)


# ------------------------------------------------------------ reading a DLL
def objdump(dll: str | os.PathLike) -> str:
    """``objdump -p`` of ``dll`` (its PE headers, import and export tables).

    Raises RuntimeError naming the file when no objdump is found or it fails.
    """
    tool = _tool(find_cross_compiler(), "objdump")
    if tool is None:
        raise RuntimeError(f"no {TRIPLET}-objdump or objdump to read {dll}")
    run = subprocess.run([tool, "-p", str(dll)], capture_output=True, text=True, timeout=60)
    if run.returncode != 0:
        raise RuntimeError(f"{tool} -p {dll} failed: {run.stderr.strip()[-500:]}")
    return run.stdout


def dll_imports(dll: str | os.PathLike) -> list[str]:
    """The names of the DLLs that ``dll`` imports, in the order of its import table."""
    return re.findall(r"^\s*DLL Name:\s*(\S+)", objdump(dll), flags=re.MULTILINE)


def dll_exports(dll: str | os.PathLike) -> list[str]:
    """The names ``dll`` exports, sorted (the ``[Ordinal/Name Pointer] Table`` of objdump -p)."""
    text = objdump(dll)
    start = text.find("[Ordinal/Name Pointer] Table")
    if start < 0:
        return []
    names = []
    for line in text[start:].splitlines()[1:]:
        found = re.match(r"^\s*\[\s*\d+\]\s+(\S+)\s*$", line)
        if not found:
            break
        names.append(found.group(1))
    return sorted(names)


def import_problems(dll: str | os.PathLike) -> list[str]:
    """Why ``dll`` would not load on a bare Windows: each imported DLL that is not a system
    DLL (:data:`SYSTEM_DLLS`; a python*.dll, libgcc_s*, libwinpthread*...). Empty if none."""
    return [f"{Path(dll).name} imports {name}, which is not a Windows system DLL"
            for name in dll_imports(dll) if not SYSTEM_DLLS.match(name)]


# ------------------------------------------------------------ compiling a DLL
def _exported_symbols(nm: str, objects: list[Path], prefixes) -> list[str]:
    """The global functions defined in ``objects`` whose names start with ``prefixes``."""
    run = subprocess.run([nm, "--defined-only", "-g", *map(str, objects)], capture_output=True,
                         text=True, timeout=60)
    if run.returncode != 0:
        raise RuntimeError(f"{nm} failed: {run.stderr.strip()[-500:]}")
    names = set()
    for line in run.stdout.splitlines():
        parts = line.split()
        if len(parts) == 3 and parts[1] == "T" and parts[2].startswith(tuple(prefixes)):
            names.add(parts[2])
    return sorted(names)


def compile_dll(sources, out: str | os.PathLike, *, include_dirs=(), defines=(),
                flags=FLAGS, export_prefixes=EXPORT_PREFIXES, exports=None,
                quiet: bool = False,
                warnings_are_errors: bool = False) -> tuple[Path | None, str]:
    """Cross-compile C99 ``sources`` into the win64 DLL ``out``; return ``(path, status)``.

    Parameters
    ----------
    sources : iterable of path
        The C files (each compiled on its own, objects reused from the cache of
        :mod:`.objects`, then linked together).
    out : path
        The DLL to write (its folder is created).
    include_dirs : iterable of path
        ``-I`` folders (e.g. the build dir holding the generated ``<Unit>_vars.h``).
    defines : iterable of str
        ``-D`` macros, ``"NAME"`` or ``"NAME=VALUE"``.
    flags : sequence of str
        Compile flags (default :data:`FLAGS`, those of the Linux units).
    export_prefixes : sequence of str
        The DLL exports exactly the global functions whose names start with one of these.
    exports : sequence of str, optional
        Export exactly these names instead (each must be defined by the sources).
    quiet : bool
        No "Linux-only" message when there is no cross-compiler.
    warnings_are_errors : bool
        A compiler warning fails the build (RuntimeError naming it), as the Linux build's.

    Returns
    -------
    path : Path or None
        ``out``, or None without a cross-compiler.
    status : str
        What was done, or why not.

    Raises
    ------
    RuntimeError
        When a compilation or the link fails (naming the source and the compiler's
        message), when nothing is to be exported, or when the DLL imports a DLL that is
        not a Windows system DLL (:func:`import_problems`).
    """
    cc = find_cross_compiler()
    if cc is None:
        if not quiet:
            _warn_once(NO_CROSS_COMPILER)
        return None, f"off: {NO_CROSS_COMPILER}"
    sources = [Path(s) for s in sources]
    if not sources:
        raise RuntimeError("compile_dll: no sources")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    return _compile_dll(cc, sources, out, include_dirs, defines, flags, export_prefixes,
                        exports, warnings_are_errors)


def _compile_dll(cc, sources, out, include_dirs, defines, flags, export_prefixes,
                 exports, strict) -> tuple[Path, str]:
    cflags = [*flags, "-ffunction-sections", *(f"-I{d}" for d in include_dirs),
              *(f"-D{d}" for d in defines)]
    with tempfile.TemporaryDirectory(prefix="vrcosim_win64_") as tmp:
        try:
            objects, warnings = compile_objects(cc, cflags, list(sources), Path(tmp),
                                                identity_of(cc))
        except CompileError as err:
            raise RuntimeError(str(err)) from None
        if strict and warnings:
            raise RuntimeError(f"{Path(cc[0]).name} warns on {', '.join(s.name for s in sources)} "
                               f"(-Wall -Wextra must be clean): " + " | ".join(warnings[:5]))
        nm = _tool(cc, "nm")
        if exports is None:
            if nm is None:
                raise RuntimeError(f"no {TRIPLET}-nm to find the functions to export")
            names = _exported_symbols(nm, objects, export_prefixes)
        else:
            names = sorted(exports)
        if not names:
            raise RuntimeError(f"compile_dll: {', '.join(s.name for s in sources)} define no "
                               f"function starting with {', '.join(export_prefixes)} to export")
        definition = Path(tmp) / f"{out.stem}.def"
        definition.write_text(f"LIBRARY {out.name}\nEXPORTS\n"
                              + "".join(f"    {name}\n" for name in names))
        run = subprocess.run([*cc, *LINK_FLAGS, "-o", str(out), *map(str, objects),
                              str(definition), "-lm"],
                             capture_output=True, text=True, timeout=300)
        if run.returncode != 0:
            raise RuntimeError(f"linking {out.name} with {Path(cc[0]).name} failed: "
                               f"{(run.stderr or run.stdout).strip()[-2000:]}")
    problems = import_problems(out)
    if problems:
        out.unlink()
        raise RuntimeError("; ".join(problems))
    return out, (f"compiled {out.name} ({out.stat().st_size} bytes, {len(names)} exports, "
                 f"imports {', '.join(dll_imports(out))}) with {Path(cc[0]).name}")


# ------------------------------------------------------------ the FMU's side
def binaries_folder(fmi_version) -> str:
    """The folder under ``binaries/`` of a win64 DLL: ``win64`` (FMI 2.0) or
    ``x86_64-windows`` (FMI 3.0). Raises ValueError naming a version that is neither."""
    version = str(fmi_version).strip()
    if version in ("2", "2.0"):
        return FMI2_PLATFORM
    if version in ("3", "3.0"):
        return FMI3_PLATFORM
    raise ValueError(f"fmi_version must be 2 or 3 (or 2.0, 3.0), got {fmi_version!r}")


def windows_flags(flags) -> tuple[str, ...]:
    """The Linux build's compile ``flags`` for the DLL: without ``-fPIC``, ``-shared`` and
    ``-fvisibility=...`` (PE has no such thing: the .def file chooses the exports), with
    ``-Wall -Wextra``; the float flags (``-O3 -std=c99 -ffp-contract=off``) unchanged."""
    dropped = [f for f in flags if f not in ("-fPIC", "-fpic", "-shared")
               and not f.startswith("-fvisibility")]
    return tuple(dropped) + tuple(f for f in ("-Wall", "-Wextra") if f not in dropped)


def write_windows_binary(archive, stage: str | os.PathLike, model_identifier: str, fmi_version,
                         c_files, flags) -> tuple[str | None, str]:
    """The native builder's one call: cross-compile the FMU's C files (``c_files``, names
    in the folder ``stage``, which holds the generated headers too) with the Linux build's
    ``flags`` (:func:`windows_flags`) and write the DLL into the open zip ``archive`` as
    ``binaries/<win64|x86_64-windows>/<model_identifier>.dll``.

    Returns ``(name in the archive, status)``, or ``(None, why)`` without the
    cross-compiler (the FMU is then Linux-only; said once on standard error). Raises the
    builder's NativeBuildError when the cross-compilation fails or warns, or the DLL would
    import a non-system DLL.
    """
    stage = Path(stage)
    out = stage / "build-win64" / f"{model_identifier}.dll"
    try:
        dll, status = compile_dll([stage / name for name in c_files], out, include_dirs=[stage],
                                  flags=windows_flags(flags), warnings_are_errors=True)
    except RuntimeError as err:
        raise NativeBuildError(f"win64 binary of {model_identifier}: {err}") from None
    if dll is None:
        return None, status
    name = f"binaries/{binaries_folder(fmi_version)}/{model_identifier}.dll"
    info = zipfile.ZipInfo(name, datetime.datetime.now().timetuple()[:6])
    info.external_attr = 0o755 << 16
    archive.writestr(info, dll.read_bytes(), compress_type=zipfile.ZIP_DEFLATED)
    return name, status


def platforms_text(fmu: str | os.PathLike) -> str:
    """What :func:`platforms` says, for the build's message: ``"linux64, win64"``, or
    ``"platforms linux64 only; win64 needs ..."`` when no Windows binary is in it."""
    found = platforms(fmu)
    if any(p in (FMI2_PLATFORM, FMI3_PLATFORM) for p in found):
        return "platforms " + ", ".join(found)
    return "platforms " + ", ".join(found) + " only; win64 needs gcc-mingw-w64-x86-64"


_LIBRARY_SUFFIXES = (".so", ".dll", ".dylib")


def platforms(fmu: str | os.PathLike) -> list[str]:
    """The platforms an FMU (a ``.fmu`` file or an extracted folder) holds a binary for:
    the folders ``binaries/<platform>/`` with ``<modelIdentifier>.so|.dll|.dylib`` in them,
    sorted, for the model identifier(s) of its modelDescription.xml."""
    path = Path(fmu)
    if path.is_dir():
        names = [p.relative_to(path).as_posix() for p in path.rglob("*") if p.is_file()]
        md = (path / "modelDescription.xml").read_bytes()
    else:
        with zipfile.ZipFile(path) as archive:
            names = archive.namelist()
            md = archive.read("modelDescription.xml")
    root = ET.fromstring(md)
    ids = {e.get("modelIdentifier") for e in root if e.get("modelIdentifier")}
    found = set()
    for name in names:
        parts = name.split("/")
        if (len(parts) == 3 and parts[0] == "binaries" and parts[2].endswith(_LIBRARY_SUFFIXES)
                and parts[2].rsplit(".", 1)[0] in ids):
            found.add(parts[1])
    return sorted(found)


# ------------------------------------------------------------ wine (tests, measurements)
def find_wine() -> str | None:
    """The wine loader for 64-bit programs: ``wine64``, else ``wine`` (Debian's wine64
    package installs ``/usr/lib/wine/wine64``), or None."""
    exe = shutil.which("wine64")
    if exe:
        return exe
    for path in ("/usr/lib/wine/wine64", "/usr/lib/x86_64-linux-gnu/wine/wine64"):
        if os.access(path, os.X_OK):
            return path
    return shutil.which("wine")


def _wineserver(wine: str) -> str | None:
    """The wineserver beside ``wine`` or on PATH, or None."""
    for path in (Path(wine).with_name("wineserver"), Path("/usr/lib/wine/wineserver")):
        if os.access(path, os.X_OK):
            return str(path)
    return shutil.which("wineserver")


def wine_env(prefix: str | os.PathLike, base: dict | None = None) -> dict[str, str]:
    """The environment to run wine in ``prefix``: WINEPREFIX, WINEDEBUG=-all, no display,
    no Mono/Gecko installer prompt (WINEDLLOVERRIDES), HOME kept for wine's own files."""
    env = dict(os.environ if base is None else base)
    env.update(WINEPREFIX=str(prefix), WINEDEBUG="-all", WINEARCH="win64",
               WINEDLLOVERRIDES="mscoree=;mshtml=", DISPLAY="")
    env.setdefault("HOME", str(Path(prefix).parent))
    env.setdefault("PATH", "/usr/bin:/bin")
    return env


def run_to_files(args, env: dict, timeout: float = 600) -> subprocess.CompletedProcess:
    """Run a wine program ``args`` (``[wine, program, ...]``) with its output in temporary
    files, not pipes: the server and the services it starts inherit the program's output
    and keep a pipe open for seconds after the program ended. Return its status and its
    output as text."""
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        done = subprocess.run(args, env=env, stdout=out, stderr=err, timeout=timeout)
        out.seek(0)
        err.seek(0)
        return subprocess.CompletedProcess(done.args, done.returncode,
                                           out.read().decode(errors="replace"),
                                           err.read().decode(errors="replace"))


def wine_prefix(prefix: str | os.PathLike, timeout: float = 600) -> tuple[str, float]:
    """Initialise the wine prefix ``prefix`` (``wineboot --init``); return ``(wine, seconds
    it took)``.

    Nothing waits for the processes wineboot leaves running (the server writes the registry
    files, ``system.reg``, when it exits: ``wineserver --wait`` took 5 s more); the next
    programs use them (run them with :func:`run_to_files`). Stop them with ``wineserver -k``
    in the prefix's environment (:func:`wine_env`).

    Raises RuntimeError when wine is missing or the initialisation fails.
    """
    wine = find_wine()
    if wine is None:
        raise RuntimeError("no wine64 or wine on PATH (Debian: apt-get install wine64)")
    env = wine_env(prefix)
    start = time.perf_counter()
    run = run_to_files([wine, "wineboot", "--init"], env, timeout)
    seconds = time.perf_counter() - start
    if run.returncode != 0 or not (Path(prefix) / "drive_c" / "windows" / "system32").is_dir():
        raise RuntimeError(f"wineboot --init in {prefix} failed (status {run.returncode}): "
                           f"{(run.stderr or run.stdout).strip()[-1000:]}")
    return wine, seconds
