"""Analysis layer: pure functions of numpy arrays.

* :mod:`.dynamics` -- spectra, phase trajectories, Poincare sections, largest Lyapunov
  exponents (Wolf's time-series method, Benettin's two-trajectory method), motion class.
* :mod:`.comfort` -- ISO 2631-1 Wk weighting, weighted rms, crest factor, VDV, comfort band.
* :mod:`.road_damage` -- dynamic load coefficient and fourth-power road-damage factor.
"""

from . import comfort, dynamics, road_damage  # noqa: F401

__all__ = ["comfort", "dynamics", "road_damage"]
