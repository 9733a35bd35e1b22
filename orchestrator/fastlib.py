"""The host side's compiled library (``cosim/fastloop.c``): loading it, and the CSV rows.

:func:`library` compiles ``fastloop.c`` on first use with the FMU builder's compiler
discovery into ``cache_root()/host`` (keyed by the source, the compiler and the flags) and
loads it; without a compiler, or with ``VRCOSIM_FAST_LOOP=off``, it is None and the callers
keep their Python paths (the same results). :mod:`vrcosim.cosim.fastloop` runs the masters'
steps in it; this module sits below the results (which write their CSV text with
:func:`format_rows`) and above the FMU side only.

:func:`format_rows` writes rows as CSV lines with every value as ``repr(float)`` writes it:
the shortest digits that read back as the double, the nearest of them (Ulf Adams's Ryu, the
digits of Python's own dtoa mode 0), in repr's layout, so a file is byte for byte what the
Python writer (:func:`vrcosim.results.files.csv_line`) wrote, and ``fmpy.util.read_csv`` reads
every value back exactly (tests/test_fastloop.py checks both against ``repr``).
"""
from __future__ import annotations

import ctypes
import hashlib
import os
import subprocess
from ctypes import c_double, c_int, c_long, c_void_p
from pathlib import Path
from typing import Optional

import numpy as np

from vrcosim.fmus.cache import cache_root
from vrcosim.fmus.compiler import compiler_identity, find_compiler
from vrcosim.fmus.objects import CompileError, build_library

__all__ = ["ENV", "SOURCE", "FLAGS", "VERSION", "library", "report", "format_rows",
           "repr_text", "ryu_tables"]

#: environment variable: ``on`` (default) or ``off`` (the Python loops)
ENV = "VRCOSIM_FAST_LOOP"
SOURCE = Path(__file__).resolve().parent / "cosim" / "fastloop.c"
#: no contraction: the one sum of the loop, ``t0 + n * h``, is Python's (no fused multiply-add)
FLAGS = ("-O2", "-std=c99", "-ffp-contract=off", "-fPIC", "-shared")
VERSION = 3
_LOADED: Optional[tuple] = None      # (CDLL,) once loaded
_REPORT = "not loaded"


def _wanted() -> bool:
    value = os.environ.get(ENV, "").strip().lower() or "on"
    if value not in ("on", "off"):
        raise ValueError(f"`{ENV}` must be on or off, got {value!r}")
    return value == "on"


def _compile() -> tuple[Optional[Path], str]:
    cc = find_compiler()
    if cc is None:
        return None, "no C compiler found ($CC, gcc, cc)"
    identity = compiler_identity()
    key = hashlib.sha256(b"\n".join([SOURCE.read_bytes(), identity.encode(),
                                     *(f.encode() for f in FLAGS)])).hexdigest()[:16]
    target = cache_root() / "host" / f"fastloop-{key}.so"
    if target.is_file():
        return target, f"cached {target.name}"
    try:
        build_library(cc, FLAGS, [SOURCE], target, identity)
    except CompileError as err:           # the source's or the link's
        detail = " | ".join(err.output.strip().splitlines()[-3:])
        return None, f"compiling {SOURCE.name} failed: {detail}"
    except (OSError, subprocess.SubprocessError) as err:
        return None, f"compiling {SOURCE.name} failed: {type(err).__name__}: {err}"
    return target, f"compiled {target.name}"


def library():
    """``(cdll,)``: the compiled ``fastloop.c``, or None (see :func:`report`)."""
    global _LOADED, _REPORT
    try:
        if not _wanted():
            _REPORT = f"off (${ENV})"
            return None
    except ValueError as err:
        _REPORT = f"off: {err}"
        return None
    if _LOADED is not None:
        return _LOADED
    if not SOURCE.is_file():
        _REPORT = f"off: {SOURCE} is missing"
        return None
    path, status = _compile()
    if path is None:
        _REPORT = f"off: {status}"
        return None
    try:
        cdll = ctypes.CDLL(str(path))
        if cdll.vr_fastloop_version() != VERSION:
            raise OSError(f"version {cdll.vr_fastloop_version()} != {VERSION}")
    except OSError as err:
        _REPORT = f"off: loading {path} failed: {err}"
        return None
    cdll.vr_format_rows.restype = c_long
    cdll.vr_format_rows.argtypes = [c_void_p, c_long, c_long, c_void_p, c_long, c_void_p,
                                    c_void_p]
    cdll.vr_repr.restype = c_long
    cdll.vr_repr.argtypes = [c_double, c_void_p, c_long, c_void_p, c_void_p]
    cdll.vr_fused_run.restype = c_int
    cdll.vr_fused_run.argtypes = ([c_void_p] * 4 + [c_long] * 4 + [c_double, c_double] +
                                  [c_long] * 4 + [c_void_p, c_long] + [c_void_p] * 5)
    cdll.vr_jacobi_run.restype = c_int
    cdll.vr_jacobi_run.argtypes = ([c_void_p, c_long] * 3 + [c_void_p, c_void_p, c_long,
                                   c_double, c_double, c_long, c_long, c_long, c_long,
                                   c_void_p, c_long] + [c_void_p] * 4)
    _LOADED = (cdll,)
    _REPORT = f"c: {status}"
    return _LOADED


def report() -> str:
    """Where the library came from, or why the Python loops run."""
    return _REPORT


# ------------------------------------------------------------------ the CSV rows
#: the longest repr of a float64 ('-2.2250738585072014e-308') and its separator
_WIDTH = 25
_TABLES = None


def ryu_tables() -> tuple[np.ndarray, np.ndarray]:
    """Ryu's two tables of 128-bit powers of five, exactly (Python integers), as
    ``{low, high}`` uint64 pairs: ``pow5_inv_split[q] = floor(2**(bitlength(5**q) - 1 +
    125) / 5**q) + 1`` (q < 342) and ``pow5_split[i]`` = the top 125 bits of ``5**i``
    (i < 326)."""
    global _TABLES
    if _TABLES is None:
        mask = (1 << 64) - 1

        def pairs(values):
            return np.array([[v & mask, v >> 64] for v in values], dtype=np.uint64)

        inverse = [(1 << ((5 ** q).bit_length() - 1 + 125)) // 5 ** q + 1 for q in range(342)]
        split = []
        for i in range(326):
            shift = (5 ** i).bit_length() - 125
            split.append(5 ** i >> shift if shift >= 0 else 5 ** i << -shift)
        _TABLES = (pairs(inverse), pairs(split))
    return _TABLES


def format_rows(block: np.ndarray) -> Optional[bytes]:
    """The CSV lines of the rows of ``block`` (2-D float64), each value as ``repr``
    writes it, joined by ``,``, each line ended by ``\\n``; None without the library."""
    loaded = library()
    if loaded is None:
        return None
    inverse, split = ryu_tables()
    block = np.ascontiguousarray(block, dtype=np.float64)
    rows, cols = block.shape
    cap = rows * cols * _WIDTH + 1
    out = ctypes.create_string_buffer(cap)
    k = loaded[0].vr_format_rows(block.ctypes.data, rows, cols, out, cap, inverse.ctypes.data,
                                 split.ctypes.data)
    if k < 0:
        raise RuntimeError(f"vr_format_rows failed ({k}) on a block of {rows} x {cols}")
    return ctypes.string_at(out, k)


def repr_text(x: float) -> Optional[str]:
    """``repr(x)`` as the C writes it (for tests); None without the library."""
    loaded = library()
    if loaded is None:
        return None
    inverse, split = ryu_tables()
    out = ctypes.create_string_buffer(32)
    k = loaded[0].vr_repr(float(x), out, 32, inverse.ctypes.data, split.ctypes.data)
    return out.raw[:k].decode()
