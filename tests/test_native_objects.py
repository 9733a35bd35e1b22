"""The object cache of the native builds (fmus/objects.py): a build reuses every
object an earlier build compiled, compiles again only what includes its configuration (a
rebuild of one configuration: only its token, fmu_token.c), and links the library that the
documented one-command build gives."""
from __future__ import annotations

import subprocess
import sys
import zipfile

import pytest

from native_drive import compiler_or_skip

pytestmark = pytest.mark.skipif(not sys.platform.startswith("linux"),
                                reason="the native binaries are built for linux x86-64 here")

#: the kernels' and the pavement model's files: they include no generated header
CONFIGURATION_FREE = {"pavement_kernel.c", "pavement_setup.c", "pavement_outputs.c",
                      "pavement_corrected.c", "pavement_creep.c"}


def _build_counting(monkeypatch, folder, **config):
    """Build the native Pavement.fmu into ``folder``; return it and the C files compiled."""
    import vrcosim.fmus.objects as objects
    from vrcosim.fmus.native.build import build_native_fmu

    compiled, real_run = [], subprocess.run

    def counting_run(cmd, *args, **kwargs):
        if "-c" in cmd:
            compiled.append(str(cmd[cmd.index("-c") + 1]).rsplit("/", 1)[-1])
        return real_run(cmd, *args, **kwargs)

    monkeypatch.setattr(objects.subprocess, "run", counting_run)
    path = build_native_fmu("Pavement", folder, fmi=2, **config)
    monkeypatch.setattr(objects.subprocess, "run", real_run)
    return path, compiled


def test_a_second_build_compiles_only_what_holds_its_configuration_and_links_the_documented_library(
        tmp_path, monkeypatch):
    compiler_or_skip()
    # the session's cache (tests/conftest.py): the first build fills it where it lacks an
    # object; the second, of another configuration and token, must find every other one
    first, _ = _build_counting(monkeypatch, tmp_path / "a")
    second, compiled_second = _build_counting(monkeypatch, tmp_path / "b", loads=7)
    sources = {n.rsplit("/", 1)[-1] for n in zipfile.ZipFile(first).namelist()
               if n.startswith("sources/") and n.endswith(".c")}
    # the FMI layer (fmi_core.c, fmi2.c) names no unit nor size: only the unit's own file,
    # its descriptor and its token hold the configuration (7 loads: no other test builds
    # that count, so the first two are compiled here too; the token always is)
    assert "fmu_token.c" in compiled_second, compiled_second
    assert set(compiled_second) <= {"fmu_token.c", "fmu_unit.c", "pavement_unit.c"}, \
        compiled_second
    assert set(compiled_second) < sources and not set(compiled_second) & CONFIGURATION_FREE
    # the library equals the one command of BUILD.txt run on the FMU's own sources
    folder = tmp_path / "x"
    with zipfile.ZipFile(second) as z:
        z.extractall(folder)
    command = (folder / "sources" / "BUILD.txt").read_text().splitlines()[1].split()
    assert command[-6:] == ["-I", ".", "-o", "Pavement.so", "*.c", "-lm"], command
    flags = command[1:-6]
    reference = tmp_path / "reference.so"
    c_files = sorted(str(p) for p in (folder / "sources").glob("*.c"))
    run = subprocess.run(["gcc", *flags, "-I", str(folder / "sources"), "-o", str(reference),
                          *c_files, "-lm"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    built = (folder / "binaries" / "linux64" / "Pavement.so").read_bytes()
    assert built == reference.read_bytes()


def test_a_rebuild_of_one_configuration_compiles_only_its_token(tmp_path, monkeypatch):
    """Two builds of one configuration differ in their instantiation token only, and only
    fmu_token.c holds it: the second build compiles that file alone."""
    from fmpy import read_model_description

    compiler_or_skip()
    first, _ = _build_counting(monkeypatch, tmp_path / "a", loads=8)
    second, compiled_second = _build_counting(monkeypatch, tmp_path / "b", loads=8)
    assert compiled_second == ["fmu_token.c"], compiled_second
    guids = [read_model_description(str(path)).guid for path in (first, second)]
    assert guids[0] != guids[1]
    for path, guid in zip((first, second), guids):
        with zipfile.ZipFile(path) as z:
            assert f'"{guid}"' in z.read("sources/fmu_token.c").decode()


def test_a_cached_object_that_warned_still_fails_the_build(tmp_path, monkeypatch):
    """The warnings are kept with the object: a warning is not lost on a cache hit."""
    import vrcosim.fmus.objects as objects
    from vrcosim.fmus.objects import compile_object

    compiler_or_skip()
    monkeypatch.setenv("VRCOSIM_FMU_CACHE", str(tmp_path / "cache"))
    source = tmp_path / "warn.c"
    source.write_text("int f(int unused) { return 1; }\n")
    flags = ["-std=c99", "-Wall", "-Wextra", "-fPIC"]
    first = compile_object(["gcc"], flags, source, tmp_path / "a.o", "gcc")
    monkeypatch.setattr(objects, "_MEMO", {})                # a new process: the disk only
    again = compile_object(["gcc"], flags, source, tmp_path / "b.o", "gcc")
    assert first and again == first and "unused" in first[0]
    assert (tmp_path / "a.o").read_bytes() == (tmp_path / "b.o").read_bytes()


def test_a_compile_error_names_the_file(tmp_path, monkeypatch):
    from vrcosim.fmus.objects import CompileError, compile_objects

    compiler_or_skip()
    monkeypatch.setenv("VRCOSIM_FMU_CACHE", str(tmp_path / "cache"))
    good, bad = tmp_path / "good.c", tmp_path / "bad.c"
    good.write_text("int g(void) { return 2; }\n")
    bad.write_text("int b(void) { return ; }\n")
    with pytest.raises(CompileError) as caught:
        compile_objects(["gcc"], ["-std=c99", "-Wall", "-Werror"], [good, bad], tmp_path / "o")
    assert caught.value.source == bad and "bad.c" in str(caught.value)


def test_another_cache_folder_starts_empty_in_the_same_process(tmp_path, monkeypatch):
    """The process's memo belongs to its cache folder: with another ``$VRCOSIM_FMU_CACHE``
    (a test's fresh cache, a user's second cache) the file is compiled again there."""
    from vrcosim.fmus import objects

    compiler_or_skip()
    source = tmp_path / "one.c"
    source.write_text("int one(void) { return 1; }\n")
    compiled, real_run = [], subprocess.run

    def counting_run(cmd, *args, **kwargs):
        if "-c" in cmd:
            compiled.append(cmd)
        return real_run(cmd, *args, **kwargs)

    monkeypatch.setattr(objects.subprocess, "run", counting_run)
    for cache in ("a", "a", "b"):
        monkeypatch.setenv("VRCOSIM_FMU_CACHE", str(tmp_path / cache))
        objects.compile_object(["gcc"], ["-std=c99", "-fPIC"], source, tmp_path / "one.o", "gcc")
    assert len(compiled) == 2                       # a, then b; the second a from the cache
    assert (tmp_path / "b" / "objects").is_dir() and any((tmp_path / "b" / "objects").glob("*.o"))
