"""The subcommands this package owns (verify, falsify, feasibility, stationary, thresholds, replay) and their
argument rules (:mod:`.args`).
"""
