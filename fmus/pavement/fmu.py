"""Pavement.fmu: the double-layer plate (:class:`~fmus.pavement.unit.PavementUnit`) as an FMI 2.0
co-simulation slave, built with pythonfmu by :mod:`fmus.build`.

A thin wrapper: the variables come from :data:`fmus.interface.PAVEMENT`, the FMI calls go
to :class:`fmus.fmi_adapter.UnitAdapter`. Only relative imports of the model code, so
the uniquely named copy of the package bundled in the FMU runs its own code.
"""
from __future__ import annotations

from ..fmi_adapter import AdaptedSlave
from ..interface import PAVEMENT
from .model import PavementParams
from .unit import PavementUnit

__all__ = ["Pavement"]


class Pavement(AdaptedSlave):
    """Viscoelastic double-layer plate; inputs ``F[i]``, ``x[i]``, ``y[i]``, ``vx[i]``."""

    author = "vrcosim"
    description = ("Viscoelastic double-layer Kirchhoff plate on a nonlinear Kelvin foundation "
                   "(Li, Yang & Chen 2013) loaded by four moving tire forces")
    license = "MIT"

    TABLE = PAVEMENT
    PARAMS = PavementParams
    UNIT = PavementUnit
    OWNER = "pavement"
