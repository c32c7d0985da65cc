"""The ground layer: plumbing shared by every flexflock package, importing no project package.

Modules: :mod:`.errors` (the exception hierarchy), :mod:`.atomic` (atomic file output, staged groups of
files), :mod:`.interrupts` (SIGINT/SIGTERM: one line, exit 130/143, nothing written, no child left),
:mod:`.cache` (the per-user content-hash cache, every entry verified before use), :mod:`.tempdirs` (a
process's private temporary folders, removed on every exit path, those of dead processes swept),
:mod:`.provenance` (versions, git revision, platform, the rerun command), :mod:`.limits` (the documented size
limits of every input), :mod:`.inputs` (reading user files as data within those limits), :mod:`.settings`
(the settings types' registry the run manifest walks, and their declared constraints), :mod:`.commandline`
(the conventions every subcommand follows: ``--json [PATH]``, output paths, ranges) and :mod:`.cli_cache`
(``flexflock cache``). Only :mod:`.inputs` needs numpy; the modules the command line loads at start (errors)
import nothing heavy.
"""
