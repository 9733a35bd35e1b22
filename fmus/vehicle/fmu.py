"""Vehicle.fmu: the 7-DOF truck (:class:`~fmus.vehicle.unit.VehicleUnit`) as an FMI 2.0
co-simulation slave, built with pythonfmu by :mod:`fmus.build`.

A thin wrapper: the variables come from :data:`fmus.interface.VEHICLE`, the FMI calls go
to :class:`fmus.fmi_adapter.UnitAdapter`. Only relative imports of the model code, so
the uniquely named copy of the package bundled in the FMU runs its own code.
"""
from __future__ import annotations

from ..fmi_adapter import AdaptedSlave
from ..interface import VEHICLE
from .model import VehicleParams
from .unit import VehicleUnit

__all__ = ["Vehicle"]


class Vehicle(AdaptedSlave):
    """Nonlinear 7-DOF heavy truck; inputs ``w[i]``, ``wdot[i]``; outputs per INTERFACE.md."""

    author = "vrcosim"
    description = ("Nonlinear 7-DOF heavy truck (Li, Yang & Chen 2013) driven by the pavement "
                   "deflection under its four tires")
    license = "MIT"

    TABLE = VEHICLE
    PARAMS = VehicleParams
    UNIT = VehicleUnit
    OWNER = "vehicle"
