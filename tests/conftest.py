"""Shared fixtures of the test suite."""
from __future__ import annotations

import fcntl
import os
import shutil
import signal
from pathlib import Path

import pytest

# A pytest-xdist worker starts with SIGINT ignored; a test process (and every process it
# starts: children inherit an ignored signal) must see Ctrl-C as a plain ``python -m pytest``
# does, Python's KeyboardInterrupt (tests/faults/test_signals.py, test_api_interrupts.py,
# test_sweep.py's interrupted sweep)
if os.environ.get("PYTEST_XDIST_WORKER") and signal.getsignal(signal.SIGINT) == signal.SIG_IGN:
    signal.signal(signal.SIGINT, signal.default_int_handler)


REPO = Path(__file__).resolve().parents[1]
#: folders of the repository that Python, pytest, linters and pip write by themselves
_TOOL_FOLDERS = {".git", ".venv", "__pycache__", ".pytest_cache", ".ruff_cache", ".mypy_cache"}


def _files_in(top: Path, skip_tools: bool) -> dict[str, tuple[int, int]]:
    """``{path: (mtime_ns, size)}`` of the files under ``top`` (without what Python and the
    tools write, :data:`_TOOL_FOLDERS` and ``*.egg-info``, if ``skip_tools``)."""
    found = {}
    for folder, dirs, files in os.walk(top):
        if skip_tools:
            dirs[:] = [d for d in dirs if d not in _TOOL_FOLDERS and not d.endswith(".egg-info")]
        for name in files:
            path = os.path.join(folder, name)
            try:
                st = os.lstat(path)
            except OSError:
                continue
            found[path] = (st.st_mtime_ns, st.st_size)
    return found


#: test files of few but long tests, in the order they start (their tests' time summed on
#: this project's 2-core machine, 2026-12-21): report 18 s, sweep faults 14 s, sweep 16 s,
#: README 11 s, the pavement unit's sanitizers 8 s, cache key 7 s, the vehicle's sanitizers
#: 5 s, heavy imports 4 s, signals 8 s. xdist's loadfile order (most tests first) started
#: them last, where the longest kept one worker busy for up to 18 s after the other ended.
LONG_FILES = ("test_report.py", "faults/test_sweep_faults.py", "test_sweep.py",
              "test_readme.py", "test_native_pavement_sanitizers.py", "test_fmu_cache_key.py",
              "test_vehicle_kernel_sanitizers.py", "test_heavy_imports.py",
              "faults/test_signals.py")


@pytest.hookimpl(trylast=True)
def pytest_collection_modifyitems(config, items):
    """The files in the order the two workers take them (``--no-loadscope-reorder`` in
    pyproject.toml keeps it): :data:`LONG_FILES` first, then the others with the most tests
    first, as xdist would order them (a file's tests keep their order)."""
    by_file: dict[str, list] = {}
    for item in items:
        by_file.setdefault(item.nodeid.split("::", 1)[0], []).append(item)
    first = [f"tests/{name}" for name in LONG_FILES]

    def place(name: str) -> tuple[int, int]:
        return (0, first.index(name)) if name in first else (1, -len(by_file[name]))

    items[:] = [item for name in sorted(by_file, key=place) for item in by_file[name]]


@pytest.fixture(scope="session", autouse=True)
def _no_test_writes_outside_temporary_folders():
    """Issue 24: no test writes outside temporary folders. The session fails (an error at
    its last test's teardown) naming each file of the repository that appeared or changed
    while it ran (a file edited by hand meanwhile too). The user's FMU cache,
    ``~/.cache/vrcosim``, is checked the same way where nothing else can write there, in CI
    (``$CI`` set: a fresh machine); elsewhere (a vrcosim run or another checkout's tests may
    build there meanwhile) what appeared there is a warning."""
    home_cache = Path.home() / ".cache" / "vrcosim"
    before = _files_in(REPO, True), _files_in(home_cache, False)
    yield
    after = _files_in(REPO, True), _files_in(home_cache, False)
    written = [sorted(p for p, stamp in now.items() if was.get(p) != stamp)
               for was, now in zip(before, after)]
    if os.environ.get("CI"):
        written = [written[0] + written[1], []]
    if written[1]:
        import warnings

        warnings.warn(f"{len(written[1])} file(s) written into {home_cache} while the tests ran "
                      f"(by a test, or by another process: not checked outside CI): "
                      + ", ".join(written[1][:10]), stacklevel=2)
    assert not written[0], (f"{len(written[0])} file(s) written outside temporary folders "
                            f"while the tests ran: " + ", ".join(written[0][:20]))


@pytest.fixture(scope="session", autouse=True)
def _fmu_cache_in_a_tmp_folder(tmp_path_factory):
    """The whole session (and every process it starts) builds FMUs and kernels into a
    session folder, never into the user's ``~/.cache/vrcosim`` (``$VRCOSIM_FMU_CACHE``);
    a test that sets its own with ``monkeypatch`` still wins."""
    from vrcosim.fmus.cache import CACHE_VARIABLE

    saved = os.environ.get(CACHE_VARIABLE)
    os.environ[CACHE_VARIABLE] = str(_shared_root(tmp_path_factory) / "fmu-cache")
    yield
    if saved is None:
        os.environ.pop(CACHE_VARIABLE, None)
    else:
        os.environ[CACHE_VARIABLE] = saved


@pytest.fixture(scope="session", autouse=True)
def native_builds_linux_only():
    """Native units built in this session (and its processes) are Linux-only
    (``$VRCOSIM_MINGW_CC=off``): their win64 binaries are tests/test_native_win64.py's,
    which restores the value this fixture gives, ``$VRCOSIM_MINGW_CC`` as the session found
    it (None: unset); elsewhere the cross-compile checked nothing and cost a tenth of the
    suite's compiler time."""
    of_the_user = os.environ.get("VRCOSIM_MINGW_CC")
    os.environ["VRCOSIM_MINGW_CC"] = "off"
    yield of_the_user
    if of_the_user is None:
        os.environ.pop("VRCOSIM_MINGW_CC", None)
    else:
        os.environ["VRCOSIM_MINGW_CC"] = of_the_user


@pytest.fixture(scope="session")
def compiled_kernel():
    """The kernel library, compiled into the session's cache on first use; skips the test
    without it. (A module-level ``kernel.load_library()`` would compile at collection,
    before :func:`_fmu_cache_in_a_tmp_folder` moved the cache: into the user's.)"""
    from vrcosim.fmus import kernel

    library = kernel.load_library()
    if library is None:
        pytest.skip(f"no compiled kernel: {kernel.kernel_report()}")
    return library


def _shared_root(tmp_path_factory) -> Path:
    """The session's folder for what every test may share: this process's base temporary
    folder, or under pytest-xdist the one its workers' folders are in (the workers of one
    session share it; a lock file guards each thing built there)."""
    base = tmp_path_factory.getbasetemp()
    root = (base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base) / "shared"
    root.mkdir(exist_ok=True)
    return root


def _built_once(folder: Path, name: str, make) -> Path:
    """``folder / name``, made by ``make(staging_folder) -> path`` once per session (a
    process that finds it made, by another test or xdist worker, takes it as it is)."""
    folder.mkdir(parents=True, exist_ok=True)
    dest = folder / name
    with open(folder.with_name(folder.name + ".lock"), "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        if not dest.is_file():
            staging = folder.with_name(folder.name + f".building{os.getpid()}")
            shutil.rmtree(staging, ignore_errors=True)
            built = Path(make(staging))
            built.replace(dest)
            shutil.rmtree(staging, ignore_errors=True)
    return dest


@pytest.fixture(scope="session")
def session_fmus(tmp_path_factory):
    """The factory of our FMUs, each configuration built once per session (and once for
    all xdist workers) into one session folder:
    ``session_fmus(backend="python", fmi=2, axles=2, loads=None, units=("Vehicle",
    "Pavement"), isa="baseline") -> {unit: Path}``.

    A Vehicle.fmu depends on ``axles`` only and a Pavement.fmu on its load count only
    (``loads``, default ``2 * axles``), so each is keyed on that; ``isa`` (the kernel
    library's ISA variant, native units only) is part of the key. The native units are
    built without their win64 binaries (:func:`native_builds_linux_only`): those, and the build
    command itself, are tests/test_native_win64.py's and tests/test_native_build.py's
    own builds. The FMUs are shared: a test must not change the files (extract a copy).
    Tests of the build itself keep their own builds."""
    root = _shared_root(tmp_path_factory) / "fmus"

    def get(backend: str = "python", fmi: int = 2, axles: int = 2, loads: int | None = None,
            units=("Vehicle", "Pavement"), isa: str = "baseline") -> dict[str, Path]:
        if backend not in ("python", "native") or int(fmi) not in (2, 3):
            raise ValueError(f"session_fmus: backend {backend!r} / fmi {fmi!r}: python or "
                             f"native, 2 or 3")
        fmi = int(fmi)
        out = {}
        for unit in units:
            count = axles if unit == "Vehicle" else (2 * axles if loads is None else loads)
            sizes = {"axles": count} if unit == "Vehicle" else {"axles": 2, "loads": count}
            tag = f"{backend}-fmi{fmi}-{unit}-{count}" + (f"-{isa}" if backend == "native" else "")
            out[unit] = _built_once(root / tag, f"{unit}.fmu",
                                    lambda staging, u=unit, s=sizes: _build(backend, fmi, u, s,
                                                                            isa, staging))
        return out

    return get


def _build(backend: str, fmi: int, unit: str, sizes: dict, isa: str, out: Path) -> Path:
    if backend == "native":
        from native_drive import compiler_or_skip
        from vrcosim.fmus.native.build import build_native_fmu

        compiler_or_skip()
        return build_native_fmu(unit, out, fmi=fmi, isa=isa, **sizes)
    if fmi == 3:
        from vrcosim.fmus.build3 import build_fmu3

        return build_fmu3(unit, out, **sizes)
    from vrcosim.fmus.build import build_fmu

    return build_fmu(unit, out, **sizes)


@pytest.fixture(scope="session")
def fmu_paths(session_fmus):
    """``Vehicle.fmu`` and ``Pavement.fmu`` (python, FMI 2.0, the default configuration),
    built once per test session; ``{name: Path}``."""
    return session_fmus()
