"""The vehicle as a co-simulation unit: inputs ``w``, ``wdot``; outputs per INTERFACE.md."""
from __future__ import annotations

from typing import Any

import numpy as np

from ..integrators import QuickDirect, SecondOrderState
from ..unit import Unit
from . import model
from .model import VehicleParams

__all__ = ["VehicleUnit"]


class VehicleUnit(Unit):
    """Nonlinear 7-DOF truck driven by the pavement deflection under its tires.

    Parameters
    ----------
    params : VehicleParams
        Validated on construction (raises :class:`~fmus.params.ParameterError`).
    t0 : float
        Start time, s.
    """

    INPUTS = {"w": model.N_WHEELS, "wdot": model.N_WHEELS}

    def __init__(self, params: VehicleParams, t0: float = 0.0):
        self.params = params.validated()
        self.p = params.effective()
        super().__init__(self.p.dt, t0)
        self.zhai = QuickDirect(self.p.dt)
        zeros = np.zeros(model.N_DOF)
        self.state = QuickDirect.initial_state(zeros, zeros)

    def _accelerations(self):
        return model.accelerations(self.p, self.time, self.state.q, self.state.v,
                                   self.inputs["w"], self.inputs["wdot"])

    def outputs(self) -> dict[str, Any]:
        """Return every output at the current time from the state and the latest inputs."""
        t, q = self.time, self.state.q
        x, y, vx = model.contact_points(self.p, t)
        r, _ = model.roughness(self.p, x)
        a, tires = self._accelerations()
        return {"F": tires.on_pavement, "x": x, "y": y, "vx": vx, "z_b": q[0], "theta": q[1],
                "phi": q[2], "z_t": q[3:], "a_b": a[0], "r": r}

    def _step_once(self) -> None:
        a, _ = self._accelerations()
        self.state = self.zhai.advance(self.state, a)
        self.n += 1

    def get_state(self) -> dict[str, Any]:
        """Return a deep copy of the whole solver state (picklable)."""
        s = self.state
        return {**self._common_state(), "q": s.q.copy(), "v": s.v.copy(),
                "a_prev": s.a_prev.copy(), "steps": s.n}

    def set_state(self, state: dict[str, Any]) -> None:
        """Restore a state returned by :meth:`get_state`."""
        self._restore_common(state)
        self.state = SecondOrderState(np.array(state["q"], dtype=float, copy=True),
                                      np.array(state["v"], dtype=float, copy=True),
                                      np.array(state["a_prev"], dtype=float, copy=True),
                                      int(state["steps"]))
