"""The material coefficients of the PDE, checked when made."""

from __future__ import annotations

import math
from dataclasses import dataclass

from ._errors import SolverError


@dataclass(frozen=True)
class Coefficients:
    """Stiffness, density and damping of ``b q_uuuu + c q_uuvv + d q_vvvv + rho q_tt + eta q_t = f``.

    Parameters
    ----------
    b, d : float
        Stiffness along u and along v (the thesis's B and D), both > 0.
    c : float
        Mixed stiffness (the thesis's C), c > -2 sqrt(b d). ``b = d = D, c = 2 D`` is the isotropic
        thin plate, D times the bilaplacian.
    density : float
        Mass per unit area rho >= 0.
    damping : float
        Damping eta >= 0.

    Raises
    ------
    SolverError
        (a ValueError) naming the parameter, its value and the rule, when any value is not finite or
        breaks its rule.
    """

    b: float = 1.0
    c: float = 2.0
    d: float = 1.0
    density: float = 1.0
    damping: float = 0.0

    def __post_init__(self) -> None:
        for name in ("b", "c", "d", "density", "damping"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(
                value, "__float__"
            ):
                raise SolverError(f"coefficient {name}={value!r}: must be a real number")
            try:
                value = float(value)
            except (TypeError, ValueError):
                raise SolverError(f"coefficient {name}={value!r}: must be a real number") from None
            if not math.isfinite(value):
                raise SolverError(f"coefficient {name}={value!r}: must be finite")
            object.__setattr__(self, name, value)
        if not self.b > 0:
            raise SolverError(f"coefficient b={self.b!r}: must be > 0 (stiffness along u)")
        if not self.d > 0:
            raise SolverError(f"coefficient d={self.d!r}: must be > 0 (stiffness along v)")
        limit = -2.0 * math.sqrt(self.b * self.d)
        if not self.c > limit:
            raise SolverError(
                f"coefficient c={self.c!r}: must be > -2 sqrt(b d) = {limit!r} "
                f"(b={self.b!r}, d={self.d!r}); otherwise the operator is not elliptic"
            )
        if not self.density >= 0:
            raise SolverError(f"coefficient density={self.density!r}: must be >= 0")
        if not self.damping >= 0:
            raise SolverError(f"coefficient damping={self.damping!r}: must be >= 0")

    @property
    def is_static(self) -> bool:
        """True when density and damping are both zero: every time step is the static solve."""
        return self.density == 0.0 and self.damping == 0.0
