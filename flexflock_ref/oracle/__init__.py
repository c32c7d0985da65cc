"""The oracle for other implementations of the controller, built on the reference simulator.

Modules (one job each):

* :mod:`.state` — STATE.json, one state as data; :mod:`.view` — the scenario as the oracle sees it.
* :mod:`.pointoracle` — every quantity (mu, s, D*, e, v, omega, V, dV/dt, ...) at one state, from the
  generated kernels; :mod:`.mutations` — planted mistakes (``MUTATIONS``) for diagnosis.
* :mod:`.trace` — reading another implementation's trace (NPZ or CSV) as data.
* :mod:`.checker` — ``check``: :mod:`.compare` (continuous reference), :mod:`.diagnosis`,
  :mod:`.invariants`, :mod:`.report` (result types and text); :mod:`.graphpath` — a trace's graph
  over time (the simulator's switching rule).
* :mod:`.schemes`, :mod:`.replay`, :mod:`.advise` — fixed-step implementations (Euler, RK4, ...):
  the reference's discrete map, replay of a trace under it, step-size advice.
* :mod:`.golden` — the golden-vector suite; :mod:`.ccodegen` — C sources of the controller.

Each ``cli_*`` module is one subcommand (``check``, ``eval``, ``golden``, ``codegen``).
"""
