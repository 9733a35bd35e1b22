"""Build the native ``Vehicle.fmu`` and ``Pavement.fmu``: C FMUs (FMI 2.0 or 3.0) that need only
the C library (issue 22, docs/fmus.md "Native units").

For each unit the builder

1. writes the generated files into a stage folder: ``<Unit>_vars.h`` (:mod:`.generate`,
   from :mod:`vrcosim.fmus.interface`), ``fmu_unit.c`` (the unit behind the FMI layer, the
   only file of that layer that names the unit and its size: ``fmi_core.c``, ``fmi2.c`` and
   ``fmi3.c`` compile once for every unit and size, :mod:`vrcosim.fmus.objects`) and
   ``fmu_token.c`` (the instantiation token: the one file that differs between two builds
   of one configuration);
2. copies the C sources beside them: the FMI layer (``fmi2.c`` or ``fmi3.c``), the shared
   core (``fmi_core.c``, ``fmi_state.h``, ``unit.c``, ``unit.h``), the unit
   (``fmus/native/<vehicle|pavement>_*``) and its step kernels and set-up
   (``fmus/kernel/<vehicle|pavement>_*``), and the FMI headers (``include/``, BSD-2);
3. compiles them with the kernel library's flags (:data:`vrcosim.fmus.kernel.FLAGS`: ``-O3
   -std=c99 -ffp-contract=off``, so the FMU and the in-process kernel run the same float
   operations) plus ``-fvisibility=hidden`` (only the ``fmi2*``/``fmi3*`` functions are
   exported) into ``binaries/linux64/<id>.so`` (FMI 3.0: ``binaries/x86_64-linux``);
4. writes the modelDescription from the same tables and with the same post-processing as
   the python units (:func:`vrcosim.fmus.model_description.postprocess_model_description`,
   :func:`vrcosim.fmus.model_description.postprocess_model_description3`): the same variables, value
   references, units, dependencies and start values;
5. puts every source into the FMU's ``sources/`` (FMI 2.0: listed in the
   modelDescription's ``SourceFiles``; FMI 3.0: ``sources/buildDescription.xml``), so a
   tool can rebuild the binary elsewhere (``cc -shared -fPIC -O3 -std=c99
   -ffp-contract=off sources/*.c -lm``).

Usage: ``vrcosim build-fmus --backend native [--fmi 2|3] [--axles N] [--loads M]``.
"""
from __future__ import annotations

import datetime
import hashlib
import os
import platform
import shutil
import subprocess
import sys
import uuid
import xml.etree.ElementTree as ET
import zipfile
from pathlib import Path

from .. import compiler, interface, scratch
from ..bundle import check_configuration
from ..configuration import NATIVE_GENERATION_TOOL
from ..fmi3_adapter import TIME
from ..kernel import VARIANTS
from ..model_description import (fmi2_class, postprocess_model_description,
                                 postprocess_model_description3)
from . import generate, win64
from .errors import NativeBuildError
from ..objects import CompileError, LinkError, build_library

__all__ = ["build_native_fmu", "build_native_fmus", "native_sources", "source_hash",
           "compile_flags", "NativeBuildError", "available", "PLATFORM_FOLDER", "UNIT_IDS",
           "main_build_native"]

HERE = Path(__file__).resolve().parent
KERNEL = HERE.parent / "kernel"
INCLUDE = HERE / "include"
#: FMI version -> the binaries folder of linux x86-64
PLATFORM_FOLDER = {2: "linux64", 3: "x86_64-linux"}
#: unit -> the id written into its state blobs (fmi_core.c)
UNIT_IDS = {"Vehicle": 1, "Pavement": 2}
#: unit -> (header of its API, C prefix of the API, vars prefix, generated-macro prefix)
_API = {"Vehicle": ("vehicle_unit.h", "veh_unit_", "vehicle", "VEHICLE"),
        "Pavement": ("pavement_unit.h", "pav_unit_", "pavement", "PAVEMENT")}
_CORE = ("unit.h", "unit.c", "fmi_state.h", "fmi_core.h", "fmi_core.c")
_FMI_HEADERS = {2: ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"),
                3: ("fmi3Functions.h", "fmi3FunctionTypes.h", "fmi3PlatformTypes.h")}



def compile_flags(isa: str = "baseline") -> tuple[str, ...]:
    """The compiler flags of the native binaries: the kernel library's flags of ISA variant
    ``isa`` (:data:`vrcosim.fmus.kernel.VARIANTS`: the same float operations as the in-process
    kernel path of that variant) and hidden symbols. "baseline" runs on every x86-64;
    "avx2" only where the CPU has AVX2 and FMA."""
    if isa not in VARIANTS:
        raise ValueError(f"`isa` must be one of {', '.join(VARIANTS)}, got {isa!r}")
    return tuple(VARIANTS[isa]) + ("-fvisibility=hidden",)


def _unit_prefix(unit: str) -> str:
    return _API[unit][2]


def native_sources(unit: str, fmi: int = 2) -> list[Path]:
    """The C sources and headers of ``unit``'s FMU (without the generated headers).

    Raises NativeBuildError naming what is missing (e.g. the native pavement unit before
    fmus/native/pavement_unit.c exists).
    """
    if unit not in _API:
        raise ValueError(f"unknown unit {unit!r}; choose Vehicle or Pavement")
    if fmi not in (2, 3):
        raise ValueError(f"`fmi` must be 2 or 3, got {fmi!r}")
    prefix = _unit_prefix(unit)
    api = HERE / _API[unit][0]
    if not api.is_file() or not api.with_suffix(".c").is_file():
        raise NativeBuildError(
            f"the native {unit.lower()} unit is not in this installation: "
            f"{api.with_suffix('.c').name} and {api.name} are missing from {HERE} "
            f"(build it with `--backend python`)")
    files = [HERE / name for name in _CORE] + [HERE / f"fmi{fmi}.c"]
    files += sorted(p for p in HERE.glob(f"{prefix}_*") if p.suffix in (".c", ".h"))
    files += sorted(p for p in KERNEL.glob(f"{prefix}_*") if p.suffix in (".c", ".h"))
    files += [INCLUDE / name for name in _FMI_HEADERS[fmi]] + [INCLUDE / "LICENSE.txt"]
    missing = [str(p) for p in files if not p.is_file()]
    if missing:
        raise NativeBuildError(f"native {unit} FMU: missing sources {', '.join(missing)}")
    return files


def source_hash(fmi: int = 2, isa: str = "baseline") -> str:
    """sha256 (16 hex) of every input of a native build: the sources of both units (those
    present), the generator, the interface tables, this builder, the compiler and flags."""
    digest = hashlib.sha256()
    paths = sorted(set(HERE.glob("*.[ch]")) | set(HERE.glob("*.py")) | set(INCLUDE.glob("*"))
                   | set(KERNEL.glob("*.[ch]"))
                   | {HERE.parent / "interface.py", HERE.parent / "contract.py",
                      HERE.parent / "model_description.py", HERE.parent / "bundle.py",
                      HERE.parent / "vehicle" / "fmu_params.py", HERE.parent / "slaves" / "vehicle.py",
                      HERE.parent / "slaves" / "pavement.py"}
                   | set((HERE.parent / "vehicle").glob("*.py"))
                   | set((HERE.parent / "pavement").glob("*.py")))
    for path in paths:
        if path.is_file():
            digest.update(path.name.encode() + b"\0" + path.read_bytes() + b"\0")
    digest.update(" ".join([compiler.compiler_identity(), *compile_flags(isa), f"fmi{fmi}",
                            win64.cross_compiler_identity()]).encode())
    return digest.hexdigest()[:16]


def available(unit: str) -> tuple[bool, str]:
    """``(True, "")`` if the native ``unit`` can be built here, else ``(False, why)``."""
    if not (sys.platform.startswith("linux") and platform.machine() in ("x86_64", "AMD64")):
        return False, f"the build host is {sys.platform}/{platform.machine()}, not linux x86-64"
    if compiler.find_compiler() is None:
        return False, "no C compiler found ($CC, gcc, cc)"
    try:
        native_sources(unit)
    except NativeBuildError as err:
        return False, str(err)
    return True, ""


def _token_source(unit: str, token: str, fmi: int) -> str:
    """``fmu_token.c``: the build's instantiation token, ``vr_token`` (fmi_core.h)."""
    return "\n".join([
        f"/* fmu_token.c: generated by fmus/native/build.py for {unit}.fmu (FMI {fmi}.0): the",
        " * instantiation token of this build (the modelDescription's) */",
        '#include "fmi_core.h"', "",
        f'const char vr_token[] = "{token}";', ""])


def _unit_source(unit: str, fmi: int, isa: str = "baseline") -> str:
    """``fmu_unit.c``: the descriptor ``vr_unit`` (fmi_core.h) of ``unit``, the only file of
    the FMI layer that names the unit and its configuration: the unit's API behind
    functions of ``void *`` and its generated variable table (``<Unit>_vars.h``)."""
    header, api, prefix, macro = _API[unit]
    vars_type, unit_type = f"{prefix}_vars", api[:-1]
    origin = (f"native {header[:-2]}.c (fmus/native, FMI {fmi}.0, ISA {isa}, "
              f"vrcosim native backend)")
    return "\n".join([
        f"/* fmu_unit.c: generated by fmus/native/build.py for {unit}.fmu (FMI {fmi}.0): the unit",
        " * behind the FMI layer (fmi_core.h) */",
        "#include <stddef.h>",
        '#include "fmi_core.h"',
        f'#include "{header}"', "",
        f"static void defaults(void *vars) {{ {prefix}_vars_defaults(({vars_type} *)vars); }}",
        f"static void *create(void) {{ return {api}new(); }}",
        f"static void destroy(void *unit) {{ {api}free(({unit_type} *)unit); }}",
        "static int setup(void *unit, const void *vars, double t0, const vr_logger *log)",
        f"{{ return {api}setup(({unit_type} *)unit, (const {vars_type} *)vars, t0, log); }}",
        "static int step(void *unit, const void *vars, double t, double h, long max_steps,",
        "                const vr_logger *log)",
        f"{{ return {api}step(({unit_type} *)unit, (const {vars_type} *)vars, t, h, max_steps, "
        "log); }",
        "static int outputs(void *unit, void *vars, const vr_logger *log)",
        f"{{ return {api}outputs(({unit_type} *)unit, ({vars_type} *)vars, log); }}",
        f"static long state_size(const void *unit) {{ return {api}state_size((const {unit_type} *)unit); }}",
        "static void state_save(const void *unit, double *out)",
        f"{{ {api}state_save((const {unit_type} *)unit, out); }}",
        "static int state_load(void *unit, const double *in, long n)",
        f"{{ return {api}state_load(({unit_type} *)unit, in, n); }}", "",
        "const vr_unit_api vr_unit = {",
        f'    "{unit.lower()}", {UNIT_IDS[unit]}, "{origin}",',
        f"    sizeof({vars_type}), offsetof({vars_type}, dt),",
        f"    {prefix}_var_table, {macro}_N_VARS, {macro}_VR_CODE_ORIGIN, {macro}_VR_TIME, {macro}_N,",
        "    defaults, create, destroy, setup, step, outputs, state_size, state_save, state_load",
        "};", ""])


# ------------------------------------------------------------ modelDescription
def _start_text(var, value) -> str:
    if var.kind == "Boolean":
        return "true" if value else "false"
    if var.kind == "Real":
        return repr(float(value))
    return str(value)


def _skeleton(unit: str, table, defaults, inputs, token: str, fmi: int,
              sources: list[str]) -> bytes:
    """The modelDescription before the python units' post-processing (variables in table
    order, value references 0.., code_origin, and for FMI 3.0 time)."""
    origin = fmi2_class(unit)
    stamp = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")
    attrs = {"fmiVersion": f"{fmi}.0", "modelName": unit,
             ("guid" if fmi == 2 else "instantiationToken"): token,
             "generationTool": NATIVE_GENERATION_TOOL,
             "generationDateAndTime": stamp, "variableNamingConvention": "structured",
             "description": origin.description, "author": origin.author,
             "license": origin.license}
    root = ET.Element("fmiModelDescription", attrs)
    cs = ET.SubElement(root, "CoSimulation", modelIdentifier=unit)
    if fmi == 2:
        files = ET.SubElement(cs, "SourceFiles")
        for name in sources:
            ET.SubElement(files, "File", name=name)
    categories = ET.SubElement(root, "LogCategories")
    prefix = f"fmi{fmi}"
    for name, what in (("logStatusWarning", "Warning"), ("logStatusDiscard", "Discard"),
                       ("logStatusError", "Error"), ("logStatusFatal", "Fatal")):
        ET.SubElement(categories, "Category", name=name,
                      description=f"Log messages with {prefix}{what} status.")
    ET.SubElement(categories, "Category", name="logAll", description="Log all messages.")
    variables = ET.SubElement(root, "ModelVariables")
    kinds3 = {"Real": "Float64", "Integer": "Int32", "Boolean": "Boolean", "String": "String"}
    for vr, var in enumerate(table):
        common = {"name": var.name, "valueReference": str(vr), "description": var.description,
                  "causality": var.causality}
        if var.causality == "parameter":
            common.update(variability="fixed", initial="exact")
        elif var.causality == "input":
            common.update(variability="continuous")
        else:
            common.update(variability="continuous", initial="calculated")
        start = generate.start_value(var, defaults, inputs)
        if fmi == 2:
            sv = ET.SubElement(variables, "ScalarVariable", common)
            el = ET.SubElement(sv, var.kind)
            if start is not None:
                el.set("start", _start_text(var, start))
        else:
            el = ET.SubElement(variables, kinds3[var.kind], common)
            if start is not None:
                if var.kind == "String":
                    ET.SubElement(el, "Start", value=str(start))
                else:
                    el.set("start", _start_text(var, start))
    origin_attrs = {"name": "code_origin", "valueReference": str(generate.vr_code_origin(table)),
                    "description": "Module and file of the model code this instance runs "
                                   "(diagnostic)",
                    "causality": "local", "variability": "discrete", "initial": "calculated"}
    if fmi == 2:
        ET.SubElement(ET.SubElement(variables, "ScalarVariable", origin_attrs), "String")
    else:
        ET.SubElement(variables, "String", origin_attrs)
        ET.SubElement(variables, "Float64", name=TIME[0], valueReference=str(generate.vr_time(table)),
                      description=TIME[2], causality="independent", variability="continuous")
    ET.SubElement(root, "ModelStructure")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True)


def model_description(unit: str, token: str, fmi: int = 2, axles: int = interface.DEFAULT_AXLES,
                      loads: int | None = None, sources: list[str] | None = None) -> bytes:
    """The native FMU's modelDescription.xml (bytes)."""
    table = generate.table_of(unit, axles, loads)
    defaults = generate.defaults_of(unit, axles)
    inputs = generate.input_starts(unit, axles, loads)
    xml = _skeleton(unit, table, defaults, inputs, token, fmi, sources or [])
    if fmi == 2:
        return postprocess_model_description(xml, table, uuid.UUID(token))
    return postprocess_model_description3(xml, unit, table, uuid.UUID(token))


def build_description(unit: str, sources: list[str]) -> bytes:
    """FMI 3.0 ``sources/buildDescription.xml``: one C99 source file set, libm."""
    root = ET.Element("fmiBuildDescription", fmiVersion="3.0")
    config = ET.SubElement(root, "BuildConfiguration", modelIdentifier=unit,
                           description="cc -shared -fPIC -O3 -std=c99 -ffp-contract=off "
                                       "-fvisibility=hidden *.c -lm")
    files = ET.SubElement(config, "SourceFileSet", language="C99")
    for name in sources:
        ET.SubElement(files, "SourceFile", name=name)
    ET.SubElement(files, "IncludeDirectory", name=".")
    ET.SubElement(config, "Library", name="m")
    ET.indent(root, "  ")
    return ET.tostring(root, encoding="UTF-8", xml_declaration=True) + b"\n"


# ------------------------------------------------------------ build
def _compile(cc: list[str], stage: Path, c_files: list[str], out: Path,
             isa: str = "baseline") -> None:
    # the compilers' temporaries go where build_native_fmu's scratch.temp_inside points
    # TMPDIR (inside the stage), as do the win64 cross-compiles'; an object an earlier
    # build compiled comes from the cache (fmus/objects.py)
    try:
        warnings = build_library(cc, compile_flags(isa), [stage / n for n in c_files], out,
                                 compiler.identity_of(cc),
                                 compile_only=["-Wall", "-Wextra", f"-I{stage}"])
    except CompileError as err:          # a source's (or, LinkError, the link's) output
        detail = err.output.strip().splitlines()[-12:]
        what = (f"linking {', '.join(c_files)}" if isinstance(err, LinkError)
                else f"compiling {err.source.name}")
        raise NativeBuildError(f"{what} with {cc[0]} failed:\n  " + "\n  ".join(detail)) from None
    except (OSError, subprocess.SubprocessError) as err:
        raise NativeBuildError(f"compiling {', '.join(c_files)} failed: {type(err).__name__}: "
                               f"{err}") from None
    if warnings:
        raise NativeBuildError(f"compiling {', '.join(c_files)} gave warnings (-Wall -Wextra "
                               f"must be clean): " + " | ".join(warnings[:5]))


def build_native_fmu(unit: str, out_dir: str | Path, fmi: int = 2,
                     axles: int = interface.DEFAULT_AXLES, loads: int | None = None,
                     guid: uuid.UUID | None = None, isa: str = "baseline") -> Path:
    """Build the native ``unit`` ("Vehicle" or "Pavement") into ``out_dir``; return its path.

    ``isa``: the kernel library's ISA variant whose flags compile it (:func:`compile_flags`;
    "baseline", the default, runs on every x86-64; the cache of ``vrcosim run`` builds this
    machine's variant, :func:`vrcosim.fmu_cache.native_fmu_paths`, so the FMUs compute what
    the in-process kernels compute here).

    Raises NativeBuildError (no compiler, a unit that is not there, a failed compilation)
    and ValueError for a bad configuration.
    """
    check_configuration(axles, loads)
    flags = compile_flags(isa)
    files = native_sources(unit, fmi)
    cc = compiler.find_compiler()
    if cc is None:
        raise NativeBuildError("no C compiler found ($CC, gcc, cc) for the native backend")
    token = str(guid or uuid.uuid4())
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    dest = out_dir / f"{unit}.fmu"
    stage = scratch.make("vrcosim_native_")   # removed also by an emergency exit
    (stage / "tmp").mkdir()
    try:
        with scratch.temp_inside(stage / "tmp"):   # the compilers' temporaries go there too
            for path in files:
                shutil.copy2(path, stage / path.name)
            (stage / f"{unit}_vars.h").write_text(generate.vars_header(unit, axles, loads))
            (stage / "fmu_unit.c").write_text(_unit_source(unit, fmi, isa))
            (stage / "fmu_token.c").write_text(_token_source(unit, token, fmi))
            (stage / "BUILD.txt").write_text(
                f"{unit}.fmu (FMI {fmi}.0), built by fmus/native/build.py with\n  "
                + " ".join([Path(cc[0]).name, *flags, "-I", ".", "-o", f"{unit}.so", "*.c", "-lm"])
                + "\n(C99; keep -ffp-contract=off for the same bits)\n")
            names = sorted(p.name for p in stage.iterdir() if p.is_file())
            c_files = [n for n in names if n.endswith(".c")]
            library = stage / "build" / f"{unit}.so"
            library.parent.mkdir()
            _compile(cc, stage, c_files, library, isa)
            md = model_description(unit, token, fmi, axles, loads, c_files)
            tmp = dest.with_name(dest.name + f".tmp{os.getpid()}")
            with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
                z.writestr("modelDescription.xml", md)
                info = zipfile.ZipInfo(f"binaries/{PLATFORM_FOLDER[fmi]}/{unit}.so",
                                       datetime.datetime.now().timetuple()[:6])
                info.external_attr = 0o755 << 16
                z.writestr(info, library.read_bytes(), compress_type=zipfile.ZIP_DEFLATED)
                win64.write_windows_binary(z, stage, unit, fmi, c_files, flags)  # issue 25: win64
                for name in names:
                    if (stage / name).is_file():
                        z.write(stage / name, f"sources/{name}")
                if fmi == 3:
                    z.writestr("sources/buildDescription.xml", build_description(unit, c_files))
            tmp.replace(dest)
    finally:
        scratch.remove(stage)
    return dest


def build_native_fmus(out_dir: str | Path = "build/fmus-native", fmi: int = 2,
                      axles: int = interface.DEFAULT_AXLES, loads: int | None = None,
                      units: tuple[str, ...] = ("Vehicle", "Pavement"),
                      isa: str = "baseline") -> dict[str, Path]:
    """Build the native units ``units`` into ``out_dir``; return ``{name: path}``."""
    return {unit: build_native_fmu(unit, out_dir, fmi, axles, loads, isa=isa) for unit in units}


def main_build_native(out: str | None = None, fmi: int = 2, axles: int = interface.DEFAULT_AXLES,
                      loads: int | None = None, isa: str = "baseline") -> int:
    """``vrcosim build-fmus --backend native``: build both native FMUs, print their paths.

    A unit that cannot be built natively is reported with the reason (exit status 1); the
    others are still built.
    """
    out = out or ("build/fmus-native" if fmi == 2 else "build/fmus3-native")
    status = 0
    for unit in ("Vehicle", "Pavement"):
        try:
            path = build_native_fmu(unit, out, fmi, axles, loads, isa=isa)
        except (NativeBuildError, ValueError) as err:
            print(f"vrcosim build-fmus --backend native: {unit}.fmu not built: {err}",
                  file=sys.stderr)
            status = 1
            continue
        print(f"{unit}: {path} ({win64.platforms_text(path)})")
    return status
