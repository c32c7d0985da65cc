"""The oracle for other implementations of the controller, built on the reference simulator.

Modules (one job each):

* :mod:`.state` — STATE.json, one state as data; :mod:`.view` — the scenario as the oracle sees it.
* :mod:`.pointoracle` — every quantity (mu, s, D*, e, v, omega, V, dV/dt, ...) at one state, from the
  generated kernels; :mod:`.mutations` — planted mistakes (``MUTATIONS``) for diagnosis.
* :mod:`.trace` — reading another implementation's trace (NPZ or CSV) as data; :mod:`.bag` — a ROS 2 bag
  (MCAP, sqlite3) read as a trace; :mod:`.batch` — the traces one ``check`` call names and their verdicts.
* :mod:`.checker` — ``check``: :mod:`.compare` (continuous reference), :mod:`.diagnosis`,
  :mod:`.invariants`, :mod:`.report` (result types and text); :mod:`.graphpath` — a trace's graph
  over time (the simulator's switching rule).
* :mod:`.tableaus` (the schemes as data, without CasADi), :mod:`.schemes`, :mod:`.stepping`,
  :mod:`.replay`, :mod:`.fixedstep`, :mod:`.advise` — fixed-step implementations (Euler, RK4, ...): the
  reference's discrete map, replay of a trace under it, the outcomes of ``check --scheme``, step-size
  advice; :mod:`.periods`, :mod:`.splits` — replay on a robot's logged periods, dropped messages included.
* :mod:`.golden` — the golden-vector suite; :mod:`.ccodegen` — C sources of the controller;
  :mod:`.outputs` — multi-file outputs written all or none.

Each ``cli_*`` module is one subcommand (``check``, ``eval``, ``golden``, ``codegen``).
"""
