"""The thin FMU host (:mod:`vrcosim.fmi`): what an FMU's code leaves in the host process.

A Python FMU (pythonfmu) runs in the host's interpreter: its loader puts the FMU's
``resources`` folder first on ``sys.path`` and imports its slave, which imports
``pythonfmu`` -- from the copy our FMUs bundle in that folder when the host has not
imported its own yet. Before :func:`vrcosim.fmi.instance.host_imports_first`, the host's
later ``import pythonfmu.builder`` got the bundled copy, whose builder finds no
``resources/binaries`` beside it and builds FMUs without a binary: check-fmu's
third-party tests failed with "Cannot find shared library .../RigidRoad.so" whenever an
xdist worker ran one of our FMUs before its first build (the other worker had built the
session's FMUs, so this one had not imported the builder yet).
"""
from __future__ import annotations

import importlib.util
import os
import subprocess
import sys
import textwrap
import uuid
from pathlib import Path

import pytest

from vrcosim.fmi.description import model_description
from vrcosim.fmi.instance import CallFailed, FMI3Instance, _inside, host_imports_first


def _package(folder: Path, name: str, text: str) -> None:
    (folder / name).mkdir(parents=True)
    (folder / name / "__init__.py").write_text(f"WHO = {text!r}\n")


def test_a_bundled_copy_leaves_the_host_modules_and_the_fmus_own_module_stays(tmp_path, monkeypatch):
    monkeypatch.setattr(sys, "path", list(sys.path))
    shared, own = f"shared_{uuid.uuid4().hex}", f"own_{uuid.uuid4().hex}"
    host, extraction = tmp_path / "host", tmp_path / "vrcosim-1-x-abc"
    _package(host, shared, "host")
    _package(extraction / "resources", shared, "bundled")
    _package(extraction / "resources", own, "fmu")
    sys.path.append(str(host))
    try:
        with host_imports_first(str(extraction)):      # what a pythonfmu loader does
            sys.path.insert(0, str(extraction / "resources"))
            assert importlib.import_module(shared).WHO == "bundled"
            assert importlib.import_module(own).WHO == "fmu"
        assert shared not in sys.modules and own in sys.modules
        assert importlib.import_module(shared).WHO == "host"
        assert sys.path.index(str(host)) < sys.path.index(str(extraction / "resources"))
    finally:
        for name in (shared, own):
            sys.modules.pop(name, None)


def test_after_one_of_our_fmus_ran_the_host_imports_its_own_pythonfmu(fmu_paths, tmp_path):
    """In a fresh process (pythonfmu not imported yet): run our vehicle FMU, close it,
    import pythonfmu's builder: it is the host environment's, found here by importlib."""
    host = Path(importlib.util.find_spec("pythonfmu").origin).parent
    script = textwrap.dedent(f"""
        import sys
        from vrcosim.cosim.host import FMUUnit
        assert "pythonfmu" not in sys.modules, "pythonfmu imported before the FMU ran"
        unit = FMUUnit("vehicle", {str(fmu_paths["Vehicle"])!r}, {{}})
        unit.do_step(0.0, 1e-3)
        unit.close()
        import pythonfmu.builder
        print(pythonfmu.builder.__file__)
    """)
    env = {**os.environ, "TMPDIR": str(tmp_path)}
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          env=env, cwd=tmp_path, timeout=120)
    assert proc.returncode == 0, proc.stderr
    builder = Path(proc.stdout.strip().splitlines()[-1])
    assert builder.parent == host, f"pythonfmu.builder from {builder}, not from {host}"
    assert list((builder.parent / "resources" / "binaries").rglob("*.so"))


def test_a_failing_call_names_the_instance_the_function_and_the_status():
    err = CallFailed("road", "fmi2DoStep", 3, ["w[1] is not finite"])
    assert str(err) == "road: fmi2DoStep returned fmi2Error: w[1] is not finite"
    assert (err.instance, err.function, err.status) == ("road", "fmi2DoStep", 3)


def test_an_fmi2_description_is_refused_by_the_fmi3_instance(fmu_paths, tmp_path):
    md = model_description(fmu_paths["Vehicle"])
    with pytest.raises(ValueError, match=r"is not an FMI 3.0 co-simulation FMU \(fmiVersion '2.0'\)"):
        FMI3Instance("vehicle", md, str(tmp_path), fmu_paths["Vehicle"])


def test_the_masters_units_and_check_fmus_instances_are_the_one_hosts():
    """One home for an FMU instance (docs/architecture.md, "One home per rule")."""
    from vrcosim.apps.check_host import Check2Instance, Check3Instance
    from vrcosim.apps.sweep.units import PooledUnit
    from vrcosim.cosim.host import FMU3Unit, FMUUnit
    from vrcosim.fmi.instance import FMI2Instance

    for fmi2 in (FMUUnit, PooledUnit, Check2Instance):
        assert issubclass(fmi2, FMI2Instance), fmi2
    for fmi3 in (FMU3Unit, Check3Instance):
        assert issubclass(fmi3, FMI3Instance), fmi3
    for kind in (FMUUnit, FMU3Unit, Check2Instance, Check3Instance):   # the host's calls
        assert all(getattr(kind, name) is getattr(kind.__mro__[-2], name)
                   for name in ("call", "set_parameters", "get_state", "release")), kind


def test_a_live_extraction_stays_whatever_its_pid_says_and_a_killed_ones_goes(fmu_paths, tmp_path,
                                                                             monkeypatch):
    """Two processes: one holds an extraction, the other cleans up stale folders. Seen from
    another PID namespace (a container, a sandbox sharing the temp directory) the holder's
    PID runs no process -- ``pid_alive`` says False here -- yet its folder is live; once the
    holder is killed (SIGKILL: no clean-up of its own) the folder is stale."""
    from vrcosim.fmi import archive

    script = textwrap.dedent(f"""
        import sys
        from vrcosim.fmi import archive
        print(archive.acquire({str(fmu_paths["Pavement"])!r}), flush=True)
        sys.stdin.readline()
    """)
    holder = subprocess.Popen([sys.executable, "-c", script], stdin=subprocess.PIPE,
                              stdout=subprocess.PIPE, text=True, cwd=tmp_path,
                              env={**os.environ, "TMPDIR": str(tmp_path)})
    try:
        folder = Path(holder.stdout.readline().strip())
        assert folder.parent == tmp_path and (folder / "modelDescription.xml").is_file()
        old = 1_000_000_000
        os.utime(folder, (old, old))             # older than STALE_AFTER
        monkeypatch.setattr(archive, "pid_alive", lambda pid: False)
        assert archive.remove_stale_extractions(tmp_path) == 0
        assert (folder / "modelDescription.xml").is_file()
    finally:
        holder.kill()
        holder.wait()
    assert archive.remove_stale_extractions(tmp_path) == 1
    assert not folder.exists()


def test_inside_answers_as_realpath_does(tmp_path):
    """host_imports_first's memoized test of "resolves into the FMU's folder" gives
    os.path.realpath's answer for plain paths, links into and out of the folder, trailing
    slashes and dot segments."""
    base = os.path.realpath(tmp_path)
    root = os.path.join(base, "fmu")
    os.makedirs(os.path.join(root, "resources", "pkg"))
    os.symlink(root, os.path.join(base, "link_in"))
    os.symlink(base, os.path.join(root, "link_out"))
    paths = [f"{root}/resources/pkg", f"{root}/resources/pkg/", root, f"{root}/",
             f"{base}/link_in/resources", f"{root}/resources/pkg/..", f"{root}/link_out",
             f"{root}/link_out/fmu/x.py", f"{root}/.", f"{base}/other.py", "relative.py"]
    folders: dict = {}
    for path in paths:
        assert _inside(path, root, folders) == os.path.realpath(path).startswith(root + os.sep), path
