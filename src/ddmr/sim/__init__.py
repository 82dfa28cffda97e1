"""Simulation: scenario → kernel inputs → the compiled loop → labelled results."""

from ddmr.sim.results import Divergence, Record, SimResult, SimulationDiverged
from ddmr.sim.simulate import simulate

__all__ = ["Divergence", "Record", "SimResult", "SimulationDiverged", "simulate"]
