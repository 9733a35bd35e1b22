"""vrcosim orchestrator: masters, scenarios, CLI, analysis and sweeps."""
__version__ = "0.1.0"
