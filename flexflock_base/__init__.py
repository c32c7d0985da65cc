"""The ground layer: plumbing shared by every flexflock package, importing no project package.

Modules: :mod:`.errors` (the exception hierarchy), :mod:`.atomic` (atomic file output), :mod:`.cache`
(the per-user content-hash cache), :mod:`.provenance` (versions, git revision, platform, the rerun command).
Kept free of numpy, sympy and CasADi so that the command line can start without them.
"""
