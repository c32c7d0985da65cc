"""The subcommands this package owns (verify, falsify, feasibility, stationary, replay) and their argument rules.
"""
