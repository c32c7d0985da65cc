"""flexflock reference simulator: scenarios, the event-driven simulation (its engines in :mod:`.engines`:
CVODES, compiled, ARKODE), trajectories.

Public surface::

    from flexflock_ref import (load_scenario, Scenario, simulate, Trajectory, Event,
                               BUILTIN_SCENARIOS, scenario_to_toml)
"""
from .scenario import BUILTIN_SCENARIOS, Scenario, load_scenario, scenario_to_toml
from .simulate import simulate
from .trajectory import Event, Trajectory

__all__ = [
           "BUILTIN_SCENARIOS",
           "Event",
           "Scenario",
           "Trajectory",
           "load_scenario",
           "scenario_to_toml",
           "simulate",
]
