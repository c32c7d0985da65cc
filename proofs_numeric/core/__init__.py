"""The vocabulary and numeric tools every checker shares: verdicts, decision rules, profiles (budgets and
tolerances), search spaces and searchers, the witness writer, task execution (serial or Dask), CVODES
integration of CasADi functions, interval arithmetic (python-flint arb) and LMIs (cvxpy + Clarabel).
"""
