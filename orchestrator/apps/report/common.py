"""What the studies of the report share: their sizes (:class:`Settings`), a sweep run
through the sweep engine, a metric of its records, the verdict words, and an in-process
run that stops the report when a signal interrupted it."""
from __future__ import annotations

import dataclasses
import math
from pathlib import Path
from typing import Optional

from vrcosim.apps.run import simulate
from vrcosim.apps.sweep import parse_sweep, run_sweep

__all__ = ["Settings", "sweep_records", "metric_of", "verdict", "run_in_process"]


@dataclasses.dataclass(frozen=True)
class Settings:
    """Sizes of the studies (``quick`` shrinks all of them)."""

    quick: bool = False
    b0_stop: float = 25.0          # s, B0 study runs
    transient: float = 5.0         # s, discarded before analysis (the chapter's 5 s)
    lyapunov_duration: float = 20.0
    af_points: int = 80            # wavelengths of the amplitude-frequency curves
    af_stop: float = 10.0          # s (20 m/s from x0 = 200 m reaches 400 m)
    af_transient: float = 5.0
    effect_stop: float = 10.0
    effect_transient: float = 5.0

    @classmethod
    def make(cls, quick: bool) -> "Settings":
        if not quick:
            return cls()
        return cls(quick=True, b0_stop=4.0, transient=1.0, lyapunov_duration=0.5, af_points=6,
                   af_stop=2.0, af_transient=1.0, effect_stop=1.5, effect_transient=0.5)


def sweep_records(data: dict, out: Path, client):
    """Run the sweep of the sweep-file ``data`` into ``out`` on ``client``; return the
    sweep and its records by their parameters (``tuple(sorted(params.items()))``)."""
    sweep = parse_sweep(data, source=str(out))
    # the report draws its own figures: no sweep.png per study (it cost 1/6 of a quick report)
    result = run_sweep(sweep, out, client=client, progress=True, plot=False)
    by_params = {}
    for rec in result.records.values():
        by_params[tuple(sorted(rec["params"].items()))] = rec
    return sweep, by_params


def metric_of(records: dict, params: dict, name: str) -> float:
    """The metric ``name`` of the run with ``params`` (NaN when it failed or is missing)."""
    rec = records.get(tuple(sorted(params.items())))
    if rec is None or rec.get("status") == "failed":
        return math.nan
    return float(rec["metrics"].get(name, math.nan))


def verdict(ok: Optional[bool], partly: bool = False) -> str:
    """The verdict of a claim: reproduced, partly, not reproduced, or not checked."""
    if ok is None:
        return "not checked"
    return "reproduced" if ok else ("partly" if partly else "not reproduced")


def run_in_process(scenario):
    """Run ``scenario`` with its master, in this process; return the recorder.

    Raises
    ------
    KeyboardInterrupt
        SIGINT or SIGTERM interrupted the run (the report stops, as ``vrcosim.run`` does).
    """
    recorder = simulate(scenario)
    if recorder.info.get("status") == "interrupted":
        raise KeyboardInterrupt(f"run interrupted: {recorder.stopped}")
    return recorder
