"""The configuration matrix (issue 21): every feature with every other, as one table.

:data:`AXES` is the table: each axis names its values, and a cell is one value of every
axis. :func:`cells` is the whole product (the slow suite, ``tests/test_matrix.py``) without
the combinations that do not exist (:func:`applies`); :func:`pairwise` is a subset that
holds every pair of values of any two axes that some cell holds (the quick suite).

Axes
    ``vehicle``   what drives on the pavement (:data:`VEHICLES`): the chapter's truck,
                  ``truck3``, a 5-axle vehicle with every wheel different, ``two_trucks``,
                  a 3-axle + 2-axle fleet, a third-party FMU in the vehicle role
                  (``tests/thirdparty_fmus.py``'s quarter cars).
    ``pavement``  the pavement's (and road's) options (:data:`PAVEMENTS`), each a change of
                  the base ("full" coupling, the modal response, the hold "start", no
                  patch, nonlinear, viscoelastic, the sinusoidal road): "self", "corrected",
                  "corrected_moving", "midpoint", a contact patch, linear, elastic, an ISO
                  8608 road with the largest seed, and all of "self", "corrected_moving",
                  "midpoint" and the patch at once.
    ``master``    every master (:data:`vrcosim.cosim.masters.MASTERS`).
    ``fmi``       the FMI version of our FMUs, "2" or "3" ("-" for the monolithic solver,
                  which runs no FMU).
    ``kernel``    ``VRCOSIM_KERNEL``: "c" (the compiled kernels, the default) or "numpy".

    ``backend``   our FMUs: "python" (pythonfmu / pythonfmu3 units) or "native" (the C
                  units of fmus/native; "-" for the monolithic solver). A native unit is
                  compiled C whatever ``kernel`` says, so native cells take ``kernel = "c"``.

Nothing here imports vrcosim: the table is plain data.
"""
from __future__ import annotations

import itertools
from typing import Iterator, Sequence

#: seconds simulated in each cell (h = dt = 1 ms: 50 communication steps)
STOP_TIME = 0.05
#: the largest road seed every master and FMI version holds (a 32-bit FMI Integer)
LARGEST_SEED = 2 ** 31 - 1
#: the options every cell starts from: a small plate (the cells compare runs with one
#: another, not with the chapter) and the short run
BASE = {"pavement.NM": 6, "pavement.NN": 4, "simulation.stop_time": STOP_TIME}

#: the 5-axle vehicle with every wheel different (tests/test_vehicle_axles.py's FIVE)
FIVE = {"axles": 5, "axle_x": [3.1, 1.9, -0.7, -2.0, -3.3], "track": [2.0, 1.95, 1.85, 1.8, 1.8],
        "m_t": [200.0, 260.0, 420.0, 400.0, 380.0, 210.0, 250.0, 430.0, 390.0, 370.0],
        "k_s": [4.0e5, 5.0e5, 9.0e5, 8.5e5, 8.0e5, 4.2e5, 5.1e5, 9.3e5, 8.1e5, 7.9e5],
        "k_t": [0.8e6, 0.9e6, 1.5e6, 1.4e6, 1.45e6, 0.82e6, 0.88e6, 1.52e6, 1.41e6, 1.43e6],
        "m_b": 21000.0, "I_p": 2.1e5, "I_r": 0.8e5, "B0": 0.004}

#: vehicle -> how to make its scenario: ``scenario`` (a built-in name or a file under the
#: repository), or ``data`` (scenario sections); ``third_party``: the vehicle section is a
#: third-party FMU (its path is filled in by the runner); ``vehicles``: the key prefix of
#: each vehicle of ours (for the road options)
VEHICLES = {
    "truck": {"scenario": "paper", "vehicles": ("vehicle",)},
    "truck3": {"scenario": "scenarios/truck3.toml", "vehicles": ("vehicle",)},
    "five": {"data": {"vehicle": FIVE}, "vehicles": ("vehicle",)},
    "two_trucks": {"scenario": "scenarios/two_trucks.toml",
                   "vehicles": ("vehicles.lead", "vehicles.follow")},
    "fleet3_2": {"data": {"vehicles": {
        "tandem": {"axles": 3, "axle_x": [3.29, -0.83, -2.13], "x0": 230.0, "B0": 0.002},
        "truck": {"x0": 200.0, "B0": 0.003}}},
        "vehicles": ("vehicles.tandem", "vehicles.truck")},
    "quartercar": {"third_party": True, "vehicles": ()},
}

#: the road option: every vehicle of ours on an ISO 8608 road with the largest seed
ISO_ROAD = {"roughness": "iso8608", "road_class": "C", "seed": LARGEST_SEED}

#: pavement option -> scenario overrides over the base (``"road"``: :data:`ISO_ROAD` on
#: every vehicle of ours)
PAVEMENTS = {
    "modal": {},
    "self": {"pavement.modal_coupling": "self"},
    "corrected": {"pavement.local_response": "corrected"},
    "corrected_moving": {"pavement.local_response": "corrected_moving"},
    "midpoint": {"pavement.internal_hold": "midpoint"},
    "patch": {"pavement.patch_length": 0.25, "pavement.patch_width": 0.2},
    "linear": {"pavement.nonlinear": False},
    "elastic": {"pavement.viscoelastic": False},
    "iso_seed": {"road": ISO_ROAD},
    "all": {"pavement.modal_coupling": "self", "pavement.local_response": "corrected_moving",
            "pavement.internal_hold": "midpoint", "pavement.patch_length": 0.25,
            "pavement.patch_width": 0.2},
}

MASTERS = ("jacobi", "jacobi-lagged", "gauss-seidel", "iterative", "monolithic")

#: the table: axis -> values (the first value of an axis is its default)
AXES = {
    "vehicle": tuple(VEHICLES),
    "pavement": tuple(PAVEMENTS),
    "master": MASTERS,
    "fmi": ("2", "3"),
    "kernel": ("c", "numpy"),
    "backend": ("python", "native"),
}

#: pavement options whose outputs the native unit computes with C of its own (the static
#: correction), while the monolithic solver and the python units compute them with numpy:
#: there native jacobi equals monolithic to 1e-12 of range, not bit for bit
OWN_C_CORRECTION = ("corrected", "corrected_moving", "all")


def normal(cell: dict) -> dict:
    """``cell`` with the values that do not apply replaced: no FMI version ("-") for the
    monolithic solver."""
    out = dict(cell)
    if out.get("master") == "monolithic":
        out["fmi"] = "-"
        if "backend" in out:
            out["backend"] = "-"
    return out


def applies(cell: dict) -> bool:
    """True if ``cell`` exists: the monolithic solver runs only our models, and a
    third-party vehicle has no road options of ours."""
    vehicle = VEHICLES[cell["vehicle"]]
    if cell.get("backend") == "native" and cell["kernel"] != "c":
        return False
    if vehicle.get("third_party"):
        if cell["master"] == "monolithic" or cell["pavement"] == "iso_seed":
            return False
    return True


def cell_id(cell: dict) -> str:
    """What the cell is, e.g. ``truck3-corrected-jacobi-fmi3-c``."""
    parts = []
    for axis in AXES:
        value = cell[axis]
        if axis in ("fmi", "backend") and value == "-":
            continue
        if axis == "fmi":
            value = f"fmi{value}"
        parts.append(str(value))
    return "-".join(parts)


def cells() -> list[dict]:
    """Every cell of the product of :data:`AXES` that exists, each once."""
    seen, out = set(), []
    for values in itertools.product(*AXES.values()):
        cell = normal(dict(zip(AXES, values)))
        key = tuple(cell[a] for a in AXES)
        if key in seen or not applies(cell):
            continue
        seen.add(key)
        out.append(cell)
    return out


def twins(cell: dict) -> list[dict]:
    """The cells whose runs ``cell``'s relations compare with: the monolithic solver for
    jacobi (h = dt; our vehicles only), numpy for the kernels (for native units: the python
    units with numpy), FMI 2.0 for FMI 3.0."""
    out = []
    if cell["master"] == "jacobi" and not VEHICLES[cell["vehicle"]].get("third_party"):
        out.append(normal({**cell, "master": "monolithic"}))
    if cell.get("backend") == "native":
        out.append(normal({**cell, "kernel": "numpy", "backend": "python"}))
    elif cell["kernel"] == "c":
        out.append(normal({**cell, "kernel": "numpy"}))
    if cell["fmi"] == "3":
        out.append(normal({**cell, "fmi": "2"}))
    return out


#: relative cost of a run by pavement option, for :func:`pairwise` (the moving-load
#: correction integrates its extra flexibility at set-up, ~0.4 s per pavement instance)
COST = {"corrected_moving": 3.0, "all": 3.0, "corrected": 1.5}


def _key(cell: dict) -> tuple:
    return tuple(cell[a] for a in AXES)


def _pairs(cell: dict) -> Iterator[tuple]:
    axes = list(AXES)
    for i, a in enumerate(axes):
        for b in axes[i + 1:]:
            yield (a, cell[a], b, cell[b])


def pairwise(universe: list[dict] | None = None, first: Sequence[dict] = ()) -> list[dict]:
    """A subset of ``universe`` (default :func:`cells`) that holds every pair of values
    (of any two axes) that a cell of ``universe`` holds, and the cells ``first`` (taken
    before the greedy choice below: the pairs and runs they hold need no other cell).

    Greedy on the runs it costs: each step takes the cell with the most pairs not yet held
    per (estimated, :data:`COST`) cost of the runs it adds (itself and its :func:`twins`
    not yet run); ties go to the most pairs, then to the first in product order, so the
    subset is the same on every run. At the end every cell whose run and twins' runs are
    all made anyway joins the subset (its relations cost no run).
    """
    universe = cells() if universe is None else universe
    pairs = [frozenset(_pairs(cell)) for cell in universe]
    related = [[_key(c) for c in [cell] + twins(cell)] for cell in universe]
    price = {_key(c): COST.get(c["pavement"], 1.0)
             for cell in universe for c in [cell] + twins(cell)}
    wanted = set().union(*pairs)
    runs: set = set()
    chosen: list[int] = []
    keys = [_key(cell) for cell in universe]
    for cell in first:
        i = keys.index(_key(cell))
        chosen.append(i)
        wanted -= pairs[i]
        runs.update(related[i])
    while wanted:
        best, best_score = None, None
        for i, cell_pairs in enumerate(pairs):
            gain = len(wanted & cell_pairs)
            if not gain:
                continue
            cost = sum(price[k] for k in related[i] if k not in runs)
            score = (gain / max(cost, 1e-9), gain)
            if best_score is None or score > best_score:
                best, best_score = i, score
        chosen.append(best)
        wanted -= pairs[best]
        runs.update(related[best])
    taken = set(chosen)
    chosen += [i for i in range(len(universe))
               if i not in taken and all(k in runs for k in related[i])]
    return [universe[i] for i in chosen]
