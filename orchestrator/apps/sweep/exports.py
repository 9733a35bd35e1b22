"""The sweep's exports from its database: ``results.csv``, ``results.json`` and, with
replicates or a seed axis, ``summary.csv`` (per-cell statistics, :func:`cell_statistics`);
and the text of ``vrcosim sweep --summary``. See :mod:`.table` for the database.
"""
from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from vrcosim.analysis.metrics import METRIC_UNITS
from vrcosim.atomic import atomic_write

from .spec import Sweep
from .table import (COMPLETED, DATABASE, STATUSES, SUMMARY_CSV, TABLE_CSV, TABLE_JSON, ResultsDB,
                    dumps, format_counts, json_default, records_by_key, sweep_records)

__all__ = ["table_columns", "export_tables", "summary_columns", "cell_statistics",
           "format_summary"]


def _cell(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, float):
        return repr(value)
    return str(value).replace("\r", " ").replace("\n", " | ")


def table_columns(sweep: Sweep) -> list[str]:
    """Return the CSV columns of a sweep's results table."""
    return (["run", "key", "hash", "status"] + sweep.param_columns + list(sweep.metrics)
            + ["wall_time_s", "error", "worker", "finished_at"])


def _atomic_write(path: Path, write) -> None:
    """Write ``path`` through ``write(fh)`` (:func:`vrcosim.atomic.atomic_write`, fsynced)."""
    atomic_write(path, write, newline="", durable=True)


def export_tables(db: ResultsDB, sweep: Sweep, out_dir: Path) -> dict[str, Path]:
    """Write ``results.csv``, ``results.json`` (and ``summary.csv`` for Monte Carlo) from
    the database; return them by kind. Each file is streamed (one record in memory)."""
    out_dir = Path(out_dir)
    cols = table_columns(sweep)

    def write_csv(fh) -> None:
        writer = csv.writer(fh, lineterminator="\n")
        writer.writerow(cols)
        for rec in sweep_records(db, sweep, extra=False):
            writer.writerow([_cell(rec["params"].get(c)) if c in sweep.param_columns else
                             _cell(rec["metrics"].get(c)) if c in sweep.metrics else
                             _cell(rec.get(c)) for c in cols])

    cells = cell_statistics(sweep, records_by_key(db, sweep)) if sweep.statistic_axis else None

    def write_json(fh) -> None:
        head = {"sweep": sweep.spec(), "database": DATABASE,
                "metric_units": {m: METRIC_UNITS[m] for m in sweep.metrics}, "columns": cols}
        if cells is not None:
            head["cells"] = cells
        text = json.dumps(head, indent=1, default=json_default)
        fh.write(text[:-2] + ',\n "runs": [')   # the runs streamed into the same object
        for i, rec in enumerate(sweep_records(db, sweep, extra=True)):
            fh.write(("\n  " if i == 0 else ",\n  ") + dumps(rec))
        fh.write("\n ]\n}\n")

    files = {"csv": out_dir / TABLE_CSV, "json": out_dir / TABLE_JSON}
    _atomic_write(files["csv"], write_csv)
    _atomic_write(files["json"], write_json)
    if cells is not None:
        files["summary"] = out_dir / SUMMARY_CSV
        _atomic_write(files["summary"], lambda fh: _write_summary(fh, sweep, cells))
    return files


# --------------------------------------------------------------------------- statistics
def summary_columns(sweep: Sweep) -> list[str]:
    """Columns of ``summary.csv``: the cell's axes, counts, and per metric mean, std and
    the 95 % confidence interval of the mean."""
    stats = [f"{m}_{s}" for m in sweep.metrics for s in ("mean", "std", "ci95_low", "ci95_high")]
    return sweep.cell_axes + ["n", "n_failed", "n_missing"] + stats


def _stats(values: list[float]) -> dict:
    """Mean, sample std (ddof 1) and the Student-t 95 % interval of the mean."""
    x = np.asarray(values, dtype=float)
    n = len(x)
    if n == 0:
        return {"mean": None, "std": None, "ci95_low": None, "ci95_high": None}
    mean = float(x.mean())
    if n == 1:
        return {"mean": mean, "std": None, "ci95_low": None, "ci95_high": None}
    std = float(x.std(ddof=1))
    # scipy.stats takes ~0.9 s to import: every sweep process and Dask worker loads this
    # module, only the statistics of replicates need the t quantile
    from scipy.stats import t as student_t

    half = float(student_t.ppf(0.975, n - 1)) * std / math.sqrt(n)
    return {"mean": mean, "std": std, "ci95_low": mean - half, "ci95_high": mean + half}


def cell_statistics(sweep: Sweep, records: dict) -> list[dict]:
    """Return one entry per cell (combination of the axes other than the seed): the
    axis values, ``n`` (runs with finite metrics over which the statistics are taken),
    ``n_failed`` (recorded runs that are neither ``done`` nor ``warned``) and per metric mean, std and the
    95 % confidence interval of the mean (Student t, ``n - 1`` degrees of freedom).

    Only ``done`` and ``warned`` runs enter the statistics (a ``stopped`` run covers a shorter window,
    a ``failed`` one has no metrics). ``records`` maps run keys to records.
    """
    cells: dict[str, dict] = {}
    for run in sweep.runs:
        entry = cells.setdefault(run.cell, {"axes": json.loads(run.cell),
                                            "values": {m: [] for m in sweep.metrics},
                                            "n": 0, "n_failed": 0, "n_missing": 0})
        rec = records.get(run.key)
        if rec is None:
            entry["n_missing"] += 1
            continue
        if rec["status"] not in COMPLETED:
            entry["n_failed"] += 1
            continue
        entry["n"] += 1
        for m in sweep.metrics:
            entry["values"][m].append(rec["metrics"].get(m))
    out = []
    for entry in cells.values():
        row = dict(entry["axes"])
        row.update(n=entry["n"], n_failed=entry["n_failed"], n_missing=entry["n_missing"])
        for m, values in entry["values"].items():
            for s, v in _stats(values).items():
                row[f"{m}_{s}"] = v
        out.append(row)
    return out


def _write_summary(fh, sweep: Sweep, cells: list[dict]) -> None:
    cols = summary_columns(sweep)
    writer = csv.writer(fh, lineterminator="\n")
    writer.writerow(cols)
    for row in cells:
        writer.writerow([_cell(row.get(c)) for c in cols])


def format_summary(sweep: Sweep, db: ResultsDB) -> str:
    """Return the text of ``vrcosim sweep --summary``: counts, then per-cell statistics."""
    counts = {s: 0 for s in STATUSES}
    missing = 0
    for run in sweep.runs:
        rec = next(db.records([run.key], extra=False), None)
        if rec is None:
            missing += 1
        else:
            counts[rec["status"]] += 1
    lines = [f"{len(sweep.runs)} runs: {format_counts(counts)}, {missing} not run"]
    if not sweep.statistic_axis:
        lines.append("(no replicates or seed axis: no per-cell statistics)")
        return "\n".join(lines)
    lines.append(f"per cell over {sweep.statistic_axis}: mean, std, 95 % CI of the mean")
    buf = io.StringIO()
    cells = cell_statistics(sweep, records_by_key(db, sweep))
    width = max([len(a) for a in sweep.cell_axes] + [4])
    for row in cells:
        where = ", ".join(f"{a} = {row[a]:.6g}" if isinstance(row[a], float) else f"{a} = {row[a]}"
                          for a in sweep.cell_axes) or "all runs"
        buf.write(f"{where}  (n = {row['n']}, not done {row['n_failed']}, not run {row['n_missing']})\n")
        for m in sweep.metrics:
            mean, std = row[f"{m}_mean"], row[f"{m}_std"]
            lo, hi = row[f"{m}_ci95_low"], row[f"{m}_ci95_high"]
            fmt = (lambda v: "-" if v is None else f"{v:.6g}")
            buf.write(f"  {m:<{width}} {fmt(mean):>12} ± {fmt(std):<12} CI95 [{fmt(lo)}, {fmt(hi)}] "
                      f"{METRIC_UNITS.get(m, '')}\n")
    lines.append(buf.getvalue().rstrip("\n"))
    return "\n".join(lines)
