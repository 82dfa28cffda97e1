"""Simulation: scenario → kernel inputs → the compiled loop → labelled results."""

from ddmr.sim.budget import ResourceEstimate, estimate_resources
from ddmr.sim.results import Divergence, Record, SimResult, SimulationDiverged
from ddmr.sim.simulate import simulate

__all__ = ["Divergence", "Record", "ResourceEstimate", "SimResult", "SimulationDiverged",
           "estimate_resources", "simulate"]
