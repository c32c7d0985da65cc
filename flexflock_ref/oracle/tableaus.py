"""The fixed-step schemes as data (Butcher tableaux), without CasADi: what ``flexflock check --scheme`` accepts
is known before any numeric import. Their discrete maps are composed in :mod:`.schemes`."""
from __future__ import annotations

from dataclasses import dataclass

from flexflock_base.errors import InvalidArgument


@dataclass(frozen=True)
class Scheme:
    """An explicit Runge-Kutta scheme (Butcher tableau).

    Attributes
    ----------
    name, description : str
    order : int
        Global order of accuracy: the distance from the continuous solution scales like dt^order.
    a : tuple of tuple of float
        Strictly lower-triangular stage coefficients (row s has s entries).
    b : tuple of float
        Weights of the stages.
    """

    name: str
    description: str
    order: int
    a: tuple
    b: tuple

    @property
    def stages(self) -> int:
        return len(self.b)


SCHEMES: dict[str, Scheme] = {s.name: s for s in (
    Scheme("euler", "forward Euler: z + dt f(z)", 1, ((),), (1.0,)),
    Scheme("midpoint", "explicit midpoint: z + dt f(z + dt/2 f(z))", 2, ((), (0.5,)), (0.0, 1.0)),
    Scheme("heun", "Heun (explicit trapezoid): z + dt/2 (f(z) + f(z + dt f(z)))", 2, ((), (1.0,)), (0.5, 0.5)),
    Scheme("rk4", "classical Runge-Kutta of order 4", 4, ((), (0.5,), (0.0, 0.5), (0.0, 0.0, 1.0)),
           (1 / 6, 1 / 3, 1 / 3, 1 / 6)),
)}


def get_scheme(name: str) -> Scheme:
    """The scheme called ``name`` (InvalidArgument naming the known ones otherwise)."""
    if name not in SCHEMES:
        raise InvalidArgument(f"unknown scheme {name!r} (known: {', '.join(SCHEMES)})")
    return SCHEMES[name]
