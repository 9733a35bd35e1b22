"""The order of the quick suite's files: the longest first.

pytest-xdist (``--dist loadfile --no-loadscope-reorder``, pyproject.toml) hands out whole
files to its two workers in collection order; with the long files first and the many short
ones last, both workers finish together (by xdist's default order, by number of tests,
they ended 20 s apart). tests/conftest.py calls :func:`longest_first` on the collection.
"""
from __future__ import annotations

from pathlib import Path

TESTS = Path(__file__).resolve().parent

#: the files that take longest (test seconds summed over both workers, quick suite on an
#: idle 2-core machine, 2026-12-21: 45, 25, 18, 16, 14, 14, 14, 13, 12, 11, 11, 10)
LONGEST_FIRST = ("test_matrix.py", "test_native_win64.py", "test_report.py",
                 "faults/test_signals.py", "faults/test_sweep_faults.py", "test_sweep.py",
                 "test_fmi3.py", "test_planar_kernel.py", "test_native_build.py",
                 "test_native_pavement.py", "test_sweep_db.py", "test_fmu_isolation.py")


def longest_first(items: list) -> None:
    """Sort the collected ``items`` in place: :data:`LONGEST_FIRST` first, in that order,
    every other file after them in its own order (a stable sort: each file's tests keep
    theirs)."""
    rank = {name: i for i, name in enumerate(LONGEST_FIRST)}

    def order(item) -> int:
        try:
            name = Path(str(item.fspath)).resolve().relative_to(TESTS).as_posix()
        except ValueError:
            return len(rank)
        return rank.get(name, len(rank))

    items.sort(key=order)
