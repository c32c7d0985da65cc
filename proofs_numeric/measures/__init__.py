"""Measures on trajectories: invariants, robustness margins, the trace checks of simulated runs.
"""
