"""Each FMU runs the code it was built with: without this package, next to a different
``fmus`` package, and next to another build of itself."""
from __future__ import annotations

import json
import textwrap

import pytest

from vrcosim.fmus.build import build_fmu
from vrcosim.fmus.pavement.model import PavementParams
from vrcosim.fmus.units.pavement import PavementUnit
from vrcosim.fmus.vehicle.model import VehicleParams
from vrcosim.fmus.units.vehicle import VehicleUnit
from fmuhost import Host, run_isolated

W = (1, 2, 3, 4)
STEPS = 30
INPUTS = {
    "Vehicle": {**{f"w[{i}]": 2e-4 * i for i in W}, **{f"wdot[{i}]": 1e-3 for i in W}},
    "Pavement": {**{f"F[{i}]": 2e4 for i in W}, **{f"x[{i}]": 290.0 + i for i in W},
                 **{f"y[{i}]": 10.0 + i for i in W}, **{f"vx[{i}]": 10.0 for i in W}},
}
UNITS = {"Vehicle": (VehicleUnit, VehicleParams), "Pavement": (PavementUnit, PavementParams)}


def reference(name, output_names):
    """The outputs after STEPS steps, from the model package imported here."""
    unit_cls, params_cls = UNITS[name]
    unit = unit_cls(params_cls())
    for var, value in INPUTS[name].items():
        base, i = var[:-1].split("[")
        unit.inputs[base][int(i) - 1] = value
    for _ in range(STEPS):
        unit.do_step(1e-3)
    out = unit.outputs()
    values = []
    for var in output_names:
        if "[" in var:
            base, i = var[:-1].split("[")
            values.append(float(out[base][int(i) - 1]))
        else:
            values.append(float(out[var]))
    return [v.hex() for v in values]


CHILD = r"""
import json, sys
from fmuhost import Host
job = json.loads(sys.stdin.read())
prelude = job.get("prelude")
if prelude:
    exec(prelude)
else:
    try:
        import vrcosim
        sys.exit("vrcosim must not be importable here")
    except ImportError:
        pass
result = {}
for name, path in job["fmus"].items():
    host = Host(path, name).start()
    host.set(job["inputs"][name])
    host.step(1e-3, job["steps"])
    outs = [v.name for v in host.md.modelVariables if v.causality == "output"]
    result[name] = {"outputs": outs, "values": [x.hex() for x in host.get(outs)],
                    "origin": host.get_string("code_origin")}
    host.close()
if prelude:
    import fmus
    result["fmus_after"] = getattr(fmus, "DECOY", None)
print(json.dumps(result))
"""


def _run_child(fmu_paths, cwd, prelude=None, extra_path=()):
    job = {"fmus": {k: str(v) for k, v in fmu_paths.items()}, "inputs": INPUTS, "steps": STEPS,
           "prelude": prelude}
    run = run_isolated(CHILD, stdin=json.dumps(job), cwd=cwd, extra_path=extra_path)
    assert run.returncode == 0, run.stderr + run.stdout
    return json.loads(run.stdout.strip().splitlines()[-1])


def _check(result, name, fmu_paths):
    from fmpy import read_model_description

    guid = read_model_description(str(fmu_paths[name])).guid.replace("-", "")
    got = result[name]
    module, path = got["origin"].split(" ", 1)
    assert module == f"vrcosim_fmus_{guid}.units.{name.lower()}"
    assert f"/resources/vrcosim_fmus_{guid}/units/{name.lower()}.py" in path
    assert got["values"] == reference(name, got["outputs"])


def test_runs_where_this_package_is_not_importable(fmu_paths, tmp_path):
    result = _run_child(fmu_paths, tmp_path)
    for name in ("Vehicle", "Pavement"):
        _check(result, name, fmu_paths)


DECOY_MODULE = '''\
"""A decoy: a different `fmus` package with the same module names."""
DECOY = True
'''
DECOY_UNIT = '''\
import numpy as np
DECOY = True


class {cls}:
    INPUTS = {{}}

    def __init__(self, *args, **kwargs):
        raise RuntimeError("decoy {cls} used")

    def outputs(self):
        return {{}}
'''
DECOY_RAISING = 'raise ImportError("decoy module {name} imported")\n'


def _write_decoy(root):
    pkg = root / "fmus"
    for sub in ("", "vehicle", "pavement", "units", "slaves"):
        (pkg / sub).mkdir(parents=True, exist_ok=True)
        (pkg / sub / "__init__.py").write_text(DECOY_MODULE)
    (pkg / "units" / "vehicle.py").write_text(DECOY_UNIT.format(cls="VehicleUnit"))
    (pkg / "units" / "pavement.py").write_text(DECOY_UNIT.format(cls="PavementUnit"))
    for mod in ("interface", "params", "units/base", "integrators", "fmi_adapter",
                "fmi_adapter_core", "vehicle/model", "slaves/vehicle", "pavement/model",
                "slaves/pavement", "pavement/quadrature"):
        (pkg / f"{mod}.py").write_text(DECOY_RAISING.format(name=mod))


def test_runs_its_own_code_next_to_a_different_fmus_package(fmu_paths, tmp_path):
    decoy = tmp_path / "decoy"
    _write_decoy(decoy)
    prelude = textwrap.dedent("""
        import fmus, fmus.vehicle, fmus.units.vehicle, fmus.units.pavement
        assert fmus.DECOY and fmus.units.vehicle.DECOY, "the decoy must be the `fmus` here"
    """)
    result = _run_child(fmu_paths, tmp_path, prelude=prelude, extra_path=[decoy])
    assert result["fmus_after"] is True            # the host's own `fmus` is untouched
    for name in ("Vehicle", "Pavement"):
        _check(result, name, fmu_paths)


def test_two_builds_of_one_fmu_in_one_process(fmu_paths, tmp_path):
    """This process has the real `fmus` imported; two Vehicle builds run side by side."""
    other = build_fmu("Vehicle", tmp_path / "other")
    hosts = [Host(fmu_paths["Vehicle"], "a").start(), Host(other, "b").start(),
             Host(fmu_paths["Vehicle"], "c").start()]
    try:
        origins = [h.get_string("code_origin").split(" ")[0] for h in hosts]
        assert origins[0] == origins[2] != origins[1]
        assert all(o.startswith("vrcosim_fmus_") for o in origins)
        for h in hosts:
            h.set(INPUTS["Vehicle"])
            h.step(1e-3, STEPS)
        outs = [v.name for v in hosts[0].md.modelVariables if v.causality == "output"]
        expected = reference("Vehicle", outs)
        for h in hosts:
            assert [x.hex() for x in h.get(outs)] == expected
    finally:
        for h in hosts:
            h.close()


@pytest.mark.parametrize("name", ["Vehicle", "Pavement"])
def test_many_instantiations_in_one_process(fmu_paths, name):
    """pythonfmu's loader over-releases the slave module's dict on every instantiation."""
    import gc

    for k in range(12):
        host = Host(fmu_paths[name], f"i{k}").start()
        host.step(1e-3)
        host.close()
    gc.collect()            # once: a full collection of a test worker's heap takes 0.3 s
