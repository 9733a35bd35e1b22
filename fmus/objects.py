"""Compile C files into objects, in parallel, and reuse every object a build compiled before:
the one object cache of the native builds (the Linux library and the win64 DLL).

A native build stages the unit's and the kernels' sources in a fresh folder beside its
generated files (``<Unit>_vars.h``, the wheel or load count; ``fmu_unit.c``, the unit
behind the FMI layer; ``fmu_token.c``, the build's token). Most files include no
generated header (the FMI layer; the kernels: about three quarters of the Pavement unit's
compile time) and give the same object in every build; a rebuild of one configuration
compiles ``fmu_token.c`` alone. An object is keyed on the sha256 of the preprocessed source (``cc -E -P``: the code after every include and macro, without line
markers, so neither the stage's path nor the token of another file enters), the compiler's
identity and the flags (without ``-I`` paths); it is kept in this process and in the cache
folder (:func:`vrcosim.fmus.cache.cache_root` ``/objects``), with its warnings, so a
warning still fails the next build that takes the object from the cache.

The library linked from these objects is the one ``cc <flags> *.c -lm`` gives (that command
compiles each file on its own too; there is no link-time optimisation): the command the
FMU's ``sources/`` document. As many compilers run at once as there are CPUs. An object
enters the cache by an atomic rename, so an interrupted build leaves nothing half-written.
"""
from __future__ import annotations

import hashlib
import json
import os
import subprocess
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Sequence

from . import scratch
from .cache import cache_root

__all__ = ["CompileError", "LinkError", "compile_object", "compile_objects", "build_library"]

#: seconds one compiler run may take
TIMEOUT = 300
#: (cache folder, key) -> (object bytes, warning lines): the objects this process compiled
#: or read, by the cache they belong to (another ``$VRCOSIM_FMU_CACHE`` starts empty)
_MEMO: dict[tuple[str, str], tuple[bytes, list[str]]] = {}


class CompileError(RuntimeError):
    """A C file that did not compile; ``source`` and the compiler's ``output``."""

    def __init__(self, cc: Sequence[str], source: Path, output: str):
        self.source, self.output = Path(source), output
        super().__init__(f"{Path(cc[0]).name} could not compile {source}: {output.strip()[-2000:]}")


class LinkError(CompileError):
    """The link of compiled objects failed; ``source`` is the library, ``output`` the linker's."""


def _key(cc: Sequence[str], cflags: Sequence[str], source: Path, identity: str) -> str | None:
    try:
        pre = subprocess.run([*cc, *cflags, "-E", "-P", str(source)], capture_output=True,
                             timeout=TIMEOUT)
    except (OSError, subprocess.SubprocessError):
        return None
    if pre.returncode != 0:
        return None                       # the compile itself will say what is wrong
    digest = hashlib.sha256(pre.stdout)
    for part in [identity, *cc, *(f for f in cflags if not f.startswith("-I"))]:
        digest.update(b"\0" + part.encode())
    return digest.hexdigest()[:40]


def _cache_folder() -> Path | None:
    folder = cache_root() / "objects"
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError:
        return None                       # a cache that cannot be written: this process only
    return folder if os.access(folder, os.W_OK) else None


def _read_cached(key: str) -> tuple[bytes, list[str]] | None:
    folder = _cache_folder()
    memo = (str(folder or cache_root()), key)
    if memo in _MEMO:
        return _MEMO[memo]
    if folder is None:
        return None
    try:
        entry = (folder / f"{key}.o").read_bytes(), json.loads((folder / f"{key}.json").read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(entry[1], list):
        return None
    _MEMO[memo] = entry
    return entry


def _store(key: str, data: bytes, warnings: list[str]) -> None:
    folder = _cache_folder()
    _MEMO[(str(folder or cache_root()), key)] = (data, warnings)
    if folder is None:
        return
    for name, content in ((f"{key}.json", json.dumps(warnings).encode()), (f"{key}.o", data)):
        tmp = folder / f".{name}.{os.getpid()}.{id(data)}"
        try:                              # the warnings first: an object is complete with them
            tmp.write_bytes(content)
            os.replace(tmp, folder / name)
        except OSError:
            try:
                tmp.unlink()
            except OSError:
                pass
            return


def compile_object(cc: Sequence[str], cflags: Sequence[str], source: Path, obj: Path,
                   identity: str = "") -> list[str]:
    """Compile ``source`` into ``obj`` (or copy the object an earlier build compiled);
    return the compiler's warning lines.

    Parameters
    ----------
    cc : sequence of str
        The compiler command.
    cflags : sequence of str
        The compile flags (``-I`` paths do not enter the key; what they include does).
    source, obj : Path
        The C file and the object to write.
    identity : str
        The compiler's identity (:func:`vrcosim.fmus.compiler.identity_of`), part of the key.

    Raises
    ------
    CompileError
        The compiler failed (its output), or ran longer than :data:`TIMEOUT` seconds.
    """
    key = _key(cc, cflags, source, identity)
    cached = _read_cached(key) if key is not None else None
    if cached is not None:
        obj.write_bytes(cached[0])
        return list(cached[1])
    try:
        run = subprocess.run([*cc, *cflags, "-c", str(source), "-o", str(obj)],
                             capture_output=True, text=True, timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        raise CompileError(cc, source, f"the compiler ran longer than {TIMEOUT} s") from None
    if run.returncode != 0 or not obj.is_file():
        raise CompileError(cc, source, run.stderr or run.stdout)
    warnings = [line for line in run.stderr.splitlines() if "warning:" in line]
    if key is not None:
        _store(key, obj.read_bytes(), warnings)
    return warnings


def compile_objects(cc: Sequence[str], cflags: Sequence[str], sources: Sequence[Path],
                    folder: Path, identity: str = "") -> tuple[list[Path], list[str]]:
    """Compile every file of ``sources`` into ``folder`` (:func:`compile_object`), as many at
    once as there are CPUs; return the objects (in the order of ``sources``) and the
    warnings of all. The first :class:`CompileError` (in the order of ``sources``) is raised."""
    folder.mkdir(parents=True, exist_ok=True)
    objects = [folder / f"{k:02d}_{Path(source).stem}.o" for k, source in enumerate(sources)]
    width = max(1, min(len(objects), os.cpu_count() or 1))
    with ThreadPoolExecutor(max_workers=width) as pool:
        futures = [pool.submit(compile_object, cc, cflags, Path(source), obj, identity)
                   for source, obj in zip(sources, objects)]
        warnings = [line for future in futures for line in future.result()]
    return objects, warnings


def build_library(cc: Sequence[str], flags: Sequence[str], sources: Sequence[Path], target: Path,
                  identity: str = "", compile_only: Sequence[str] = ()) -> list[str]:
    """Compile ``sources`` (:func:`compile_objects`, with ``flags`` less ``-shared`` plus
    ``compile_only``) and link them with ``flags`` into the shared library ``target``,
    written atomically (a concurrent process sees a whole library or none); return the
    compilers' warning lines. The objects and the compilers' temporaries go into a folder
    of :func:`vrcosim.fmus.scratch.make`, removed after (also by an emergency exit).

    Raises
    ------
    CompileError
        A source did not compile.
    LinkError
        The link failed.
    OSError, subprocess.SubprocessError
        A compiler could not be run, or a file not be written.
    """
    target = Path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    tmp = target.with_name(f".{target.name}.{os.getpid()}.tmp")
    folder = scratch.make("vrcosim_cc_")
    try:
        with scratch.temp_inside(folder):
            compiled, warnings = compile_objects(
                cc, [*(f for f in flags if f != "-shared"), *compile_only], list(sources),
                folder / "objects", identity)
            run = subprocess.run([*cc, *flags, "-o", str(tmp), *map(str, compiled), "-lm"],
                                 capture_output=True, text=True, timeout=TIMEOUT)
        if run.returncode != 0 or not tmp.is_file():
            raise LinkError(cc, target, run.stderr or run.stdout)
        os.replace(tmp, target)
    finally:
        scratch.remove(folder)
        if tmp.exists():
            tmp.unlink()
    return warnings
