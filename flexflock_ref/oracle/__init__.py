"""The oracle for other implementations of the controller, built on the reference simulator.

* :mod:`.pointoracle` — every quantity (mu, s, D*, e, v, omega, V, dV/dt, ...) at one state, from the
  generated kernels; planted mistakes (``MUTATIONS``) for diagnosis.
* :mod:`.trace` — reading another implementation's trace (NPZ or CSV) as data.
* :mod:`.checker` — comparing a trace with the reference run and diagnosing the first divergence.
* :mod:`.golden` — the golden-vector suite; :mod:`.ccodegen` — C sources of the controller.

Each ``cli_*`` module is one subcommand (``check``, ``eval``, ``golden``, ``codegen``).
"""
