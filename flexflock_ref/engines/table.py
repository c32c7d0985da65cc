"""The table of engines, and how "auto" chooses one by estimated cost.

:data:`ENGINE_TABLE` maps each engine's name to its default object; a new engine is one module in this
package (an :class:`~flexflock_ref.engines.base.Engine` subclass with its options type, ``available``,
``prepare``, ``run`` and ``cost``) and one entry here, and then has to pass
``tests/flexflock_ref/engines/test_engine_exactness.py``, which runs over this table.

"auto" (:func:`auto_order`) ranks the engines that are available here (:meth:`Engine.available`: a probe,
nothing is compiled) by the estimated cost of one right-hand side's worth of work on the scenario's
system (``Engine.cost``, from the measured :class:`~flexflock_ref.engines.base.EngineCosts`: the
right-hand side, the stepper's work around it, and for "cvodes" on a switching graph its event
location by re-integration), and the simulator takes the cheapest whose
:meth:`Engine.prepare` succeeds. The graph kind does not matter: a static graph of many agents goes to
the engines at scale as a radius graph does. One rule is not a cost: scenarios of at most
``SimOptions.compiled_min_n`` agents stay on "cvodes" (the paper's small scenarios, whose log
barrier makes them stiff: implicit BDF takes far fewer steps there than an explicit method, which a
per-right-hand-side cost cannot see).
"""
from __future__ import annotations

from .arkode import ArkodeEngine
from .base import COSTS, Engine, EngineCosts
from .compiled import CompiledEngine
from .cvodes import CvodesEngine

#: name -> the engine with its default options
ENGINE_TABLE: dict[str, Engine] = {e.name: e for e in (CvodesEngine(), CompiledEngine(), ArkodeEngine())}

#: what ``simulate(engine=...)`` accepts by name
ENGINE_NAMES = ("auto", *ENGINE_TABLE)


def auto_order(sc, tolerances, costs: EngineCosts = COSTS) -> list[Engine]:
    """The engines "auto" may take for ``sc``, cheapest first (availability is the caller's to probe)."""
    if sc.n <= tolerances.compiled_min_n:
        return [ENGINE_TABLE["cvodes"]]
    return sorted(ENGINE_TABLE.values(), key=lambda e: e.cost(sc, costs))
