"""Vehicle.fmu: the 7-DOF truck (:class:`~fmus.vehicle.unit.VehicleUnit`) as an FMI 2.0
co-simulation slave, built with pythonfmu by :mod:`fmus.build`.

A thin wrapper: the variables come from :data:`fmus.interface.VEHICLE`, the FMI calls go
to :class:`fmus.fmi_adapter.UnitAdapter`. Only relative imports of the model code, so
the uniquely named copy of the package bundled in the FMU runs its own code.
"""
from __future__ import annotations

from pythonfmu import Fmi2Slave

from ..fmi_adapter import UnitAdapter, state_from_bytes, state_to_bytes
from ..interface import VEHICLE
from .model import VehicleParams
from .unit import VehicleUnit

__all__ = ["Vehicle"]


class Vehicle(Fmi2Slave):
    """Nonlinear 7-DOF heavy truck; inputs ``w[i]``, ``wdot[i]``; outputs per INTERFACE.md."""

    author = "vrcosim"
    description = ("Nonlinear 7-DOF heavy truck (Li, Yang & Chen 2013) driven by the pavement "
                   "deflection under its four tires")
    license = "MIT"

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.adapter = UnitAdapter(self, VEHICLE, VehicleParams, VehicleUnit, "vehicle")

    def setup_experiment(self, start_time, stop_time=None, tolerance=None):
        self.adapter.setup_experiment(start_time)

    def exit_initialization_mode(self):
        self.adapter.exit_initialization_mode()

    def do_step(self, current_time, step_size):
        return self.adapter.do_step(current_time, step_size)

    def _get_fmu_state(self):
        return self.adapter.get_state()

    def _set_fmu_state(self, state):
        self.adapter.set_state(state)

    _fmu_state_to_bytes = staticmethod(state_to_bytes)
    _fmu_state_from_bytes = staticmethod(state_from_bytes)
