"""The application layer: the ``flexflock`` command line, wiring each package's subcommands.

It sits above every other package and only dispatches; the subcommands live in the packages that own them
(``flexflock_base.cli_cache``, ``analysis.cli``, ``flexflock_ref.cli_*``, ``flexflock_ref.oracle.cli_*``,
``proofs_numeric.cli.*``, ``reports.cli``).
"""
