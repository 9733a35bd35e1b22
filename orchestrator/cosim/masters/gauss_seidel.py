"""Gauss-Seidel master: the units step one after the other with the newest inputs."""
from __future__ import annotations

from vrcosim.cosim.masters.fmu import FMUMaster

__all__ = ["GaussSeidel"]


class GaussSeidel(FMUMaster):
    """Step the units in dependency order, each after receiving the newest outputs."""

    name = "gauss-seidel"

    def do_step(self, t: float, h: float) -> None:
        for unit, incoming in self.cosim.sequence:
            for transfer in incoming:
                transfer.run()
            unit.do_step(t, h)
        # outputs at the new point come from the newest inputs: refresh before recording
        self.cosim.exchange_ordered()

    def row(self):
        # initialize and every step end with the ordered exchange: its reads hold the row
        return self.cosim.row_after_ordered_exchange()
