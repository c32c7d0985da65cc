"""The names of the model's parts and the plain facts about them, without sympy.

Scenario validation and the simulator's hot path need only these (which names exist, whether a potential
needs the range r, whether a policy adapts D*); the equations behind the names are in :mod:`.field`,
:mod:`.spacing` and :mod:`.potential`, whose tables a test holds equal to these.
"""
from __future__ import annotations

#: model parameters, in the order of the parameter vector p of every generated function
PARAM_NAMES = ("d_nom", "lambda", "k_f", "r")

#: built-in fields J(x, y) (any other field text is a user expression, parsed on derivation)
BUILTIN_FIELD_NAMES = ("quadratic", "cubic")

#: spacing policy -> adaptive (False: D* = d_nom, d is inert)
POLICY_ADAPTIVE = {"asp": True, "fixed": False}

#: potential -> needs_r (True: a barrier at mu = r, so the scenario must give r)
POTENTIAL_NEEDS_R = {"quadratic": False, "log_barrier": True, "rational_barrier": True}
