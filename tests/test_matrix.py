"""Every feature with every other (issue 21): the cells of the configuration matrix
(``tests/matrix.py``), each a short run, each checked by the relations that must hold.

In every cell
    * the run completes (every row recorded) and records the kernel of each of our units
      (``kernels`` of the sidecar: "c" or "numpy" as the cell asks);
    * jacobi at h = dt equals the monolithic solver bit for bit (same kernel choice);
    * the compiled kernels agree with numpy to 1e-12 of each column's range, and so do the
      native units with the python units' numpy (and jacobi over native units equals the
      monolithic solver bit for bit, but to 1e-12 of range where the native unit's static
      correction is its own C: matrix.OWN_C_CORRECTION);
    * FMI 3.0 equals FMI 2.0 bit for bit.

The quick suite runs the pairwise subset (:func:`matrix.pairwise`), the slow suite every
cell (:func:`matrix.cells`). A cell's relations compare its run with the runs of its twins
(the same cell on the monolithic solver, with numpy, with FMI 2.0); every run is made once
per session and each of our FMUs is built once per FMI version and count (a Vehicle.fmu per
axle count, a Pavement.fmu per load count) into a temporary folder.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

import matrix

REPO = Path(__file__).resolve().parents[1]
#: kernel vs numpy: at most this fraction of each column's range over the run
KERNEL_TOLERANCE = 1e-12

_RUNS: dict = {}
_SCENARIOS: dict = {}


@pytest.fixture(scope="module")
def world(tmp_path_factory, session_fmus):
    """The factory of our FMUs (the session's, tests/conftest.py; the kernels and the native
    objects come from the session's cache) and the third-party vehicle."""
    import thirdparty_fmus as tp

    try:
        car = tp.build_quarter_car_vehicle(tmp_path_factory.mktemp("matrix-thirdparty"), n=4)
        yield {"quartercar": car, "session_fmus": session_fmus}
    finally:
        _RUNS.clear()
        _SCENARIOS.clear()


def scenario_of(cell: dict, world: dict):
    """The validated scenario of ``cell`` (made once per vehicle and pavement option: the
    other axes do not change it)."""
    import tomllib

    from vrcosim.scenario import build_scenario

    key = (cell["vehicle"], cell["pavement"])
    if key in _SCENARIOS:
        return _SCENARIOS[key]
    spec = matrix.VEHICLES[cell["vehicle"]]
    options = dict(matrix.PAVEMENTS[cell["pavement"]])
    road = options.pop("road", None) or {}
    overrides = {**matrix.BASE, **options}
    for prefix in spec["vehicles"]:
        overrides.update({f"{prefix}.{name}": value for name, value in road.items()})
    parsed = [(dotted.partition(".")[0], dotted.partition(".")[2], value)
              for dotted, value in overrides.items()]
    if spec.get("third_party"):
        data = {"vehicle": {"fmu": str(world[cell["vehicle"]]), "v": 10.0, "B0": 0.002}}
    elif "data" in spec:
        data = spec["data"]
    else:
        path = REPO / spec["scenario"]
        if not path.is_file():
            path = REPO / "scenarios" / f"{spec['scenario']}.toml"
        data = tomllib.loads(path.read_text())
    scenario = build_scenario(data, parsed, name=cell["vehicle"], source=cell["vehicle"])
    _SCENARIOS[key] = scenario
    return scenario


def run(cell: dict, world: dict):
    """``(data, columns, info)`` of ``cell``'s run (made once per session)."""
    key = tuple(cell[a] for a in matrix.AXES)
    if key in _RUNS:
        return _RUNS[key]
    from vrcosim.apps.run import simulate

    backend = cell.get("backend", "python")
    scenario = scenario_of(cell, world)
    paths = None
    if cell["master"] != "monolithic":
        def paths(axles, loads, fmi=cell["fmi"]):
            return {"Vehicle": our_fmu(world, fmi, "Vehicle", axles, backend),
                    "Pavement": our_fmu(world, fmi, "Pavement", loads, backend)}
    saved = os.environ.get("VRCOSIM_KERNEL")
    os.environ["VRCOSIM_KERNEL"] = cell["kernel"]
    try:
        recorder = simulate(scenario, cell["master"], fmu_paths=paths)
    finally:
        if saved is None:
            os.environ.pop("VRCOSIM_KERNEL", None)
        else:
            os.environ["VRCOSIM_KERNEL"] = saved
    out = (recorder.data[:len(recorder)].copy(), list(recorder.columns), dict(recorder.info),
           dict(recorder.units))
    _RUNS[key] = out
    return out


def ranges(data: np.ndarray, columns: list, units: dict) -> np.ndarray:
    """Each column's range over the run; a column that (nearly) does not move -- the roll
    of a vehicle that is symmetric left to right, zero in numpy and round-off with the
    kernel -- takes the largest range of its instance's columns of the same unit (the
    roll: the pitch's), the scale its round-off is made at."""
    span = data.max(axis=0) - data.min(axis=0)
    group = {}
    for j, name in enumerate(columns):
        key = (name.split(".", 1)[0], units.get(name, ""))
        group[key] = max(group.get(key, 0.0), span[j])
    return np.array([max(span[j], group[(name.split(".", 1)[0], units.get(name, ""))])
                     for j, name in enumerate(columns)])


def our_fmu(world: dict, fmi: str, name: str, count: int, backend: str = "python") -> Path:
    """Our FMU ``name`` of FMI version ``fmi`` for ``count`` axles (Vehicle) or loads
    (Pavement), built once per session (tests/conftest.py's ``session_fmus``): a Vehicle.fmu
    does not depend on the loads nor a Pavement.fmu on the axles, so each is built once for
    all the configurations that share it (what ``vrcosim build-fmus`` builds, one at a
    time); a native unit is built for the in-process kernels' ISA variant, the same float
    operations as the monolithic solver's."""
    sizes = {"axles": count} if name == "Vehicle" else {"axles": 2, "loads": count}
    isa = "baseline"
    if backend == "native":
        from vrcosim.fmus import kernel
        isa = kernel.variant()
    return world["session_fmus"](backend, int(fmi), units=(name,), isa=isa, **sizes)[name]


def twin(cell: dict, **change) -> dict:
    return matrix.normal({**cell, **change})


def check_cell(cell: dict, world: dict) -> None:
    data, columns, info, units = run(cell, world)
    rows = round(matrix.STOP_TIME / 1e-3) + 1
    assert info.get("status") == "completed", info.get("failure") or info
    assert data.shape[0] == rows and np.isfinite(data).all()
    ours = [c["name"] for c in info["system"]["components"] if c.get("ours", True)]
    assert {info["kernels"][name] for name in ours} == {cell["kernel"]}, info["kernels"]
    third_party = matrix.VEHICLES[cell["vehicle"]].get("third_party")

    native = cell.get("backend") == "native"
    if cell["master"] == "jacobi" and not third_party:
        mono, mono_columns, _, _ = run(twin(cell, master="monolithic"), world)
        assert mono_columns == columns
        if native and cell["pavement"] in matrix.OWN_C_CORRECTION:
            span = ranges(mono, columns, units)
            assert (np.abs(data - mono) <= KERNEL_TOLERANCE * span).all(), \
                "native jacobi vs monolithic beyond 1e-12 of range"
        else:
            np.testing.assert_array_equal(data, mono, err_msg="jacobi at h = dt vs monolithic")

    if cell["kernel"] == "c":
        ref, ref_columns, _, _ = run(twin(cell, kernel="numpy", **(
            {"backend": "python"} if native else {})), world)
        assert ref_columns == columns
        span = ranges(ref, columns, units)
        worst = np.abs(data - ref) - KERNEL_TOLERANCE * span
        j = int(np.argmax(worst.max(axis=0)))
        assert worst.max() <= 0.0, (
            f"{columns[j]}: kernel vs numpy {np.abs(data - ref)[:, j].max():.3g} > "
            f"{KERNEL_TOLERANCE:g} of its range {span[j]:.3g}")

    if cell["fmi"] == "3":
        ref, ref_columns, _, _ = run(twin(cell, fmi="2"), world)
        assert ref_columns == columns
        np.testing.assert_array_equal(data, ref, err_msg="FMI 3.0 vs FMI 2.0")


#: must hold: truck3 and two_trucks with the static correction, jacobi == monolithic
MUST_HOLD = [matrix.normal({"vehicle": vehicle, "pavement": "corrected", "master": "jacobi",
                            "fmi": "2", "kernel": kernel, "backend": "python"})
             for vehicle in ("truck3", "two_trucks") for kernel in ("c", "numpy")]
#: the pairwise subset, the must-hold cells among it (their pairs and runs need no other cell)
QUICK = matrix.pairwise(first=MUST_HOLD)
EVERY = matrix.cells()


def test_the_quick_cells_hold_every_pair_of_values():
    """The quick subset covers every pair of values that some cell holds (independent
    count: all pairs of the product that pass matrix.applies)."""
    def pairs(cells):
        axes = list(matrix.AXES)
        return {(a, c[a], b, c[b]) for c in cells for i, a in enumerate(axes)
                for b in axes[i + 1:]}

    assert pairs(QUICK) == pairs(EVERY)
    assert len(QUICK) < len(EVERY) / 10
    assert len({matrix.cell_id(c) for c in EVERY}) == len(EVERY)   # ids say what a cell is


@pytest.mark.parametrize("cell", QUICK, ids=matrix.cell_id)
def test_cell(cell, world):
    check_cell(cell, world)


@pytest.mark.slow
@pytest.mark.parametrize("cell", EVERY, ids=matrix.cell_id)
def test_every_cell(cell, world):
    check_cell(cell, world)


def test_the_must_hold_cells_run_in_the_quick_suite():
    """truck3 and two_trucks with the static correction, jacobi == monolithic (issue 21's
    must-hold) are quick cells: test_cell checks them."""
    quick = {matrix.cell_id(c) for c in QUICK}
    assert all(matrix.cell_id(c) in quick for c in MUST_HOLD)
