"""Grid helpers the solver tests share: a random masked stepper case, and operator equality."""

import numpy as np

from solver import Coefficients


def masked_case(seed: int, m: int = 13, n: int = 10, h: float = 0.15):
    """(rng, h, coefficients, stepper keywords) of a random 13 x 10 masked grid with slopes; the rng,
    seeded with ``seed``, has drawn the mask."""
    rng = np.random.default_rng(seed)
    mask = np.zeros((m, n), bool)
    mask[1:-1, 1:-1] = rng.random((m - 2, n - 2)) < 0.8
    c = Coefficients(b=2.0, c=-1.0, d=1.0, density=1.5, damping=0.3)
    return rng, h, c, dict(slopes=(0.2, -0.1, 0.3, 0.0), normal=[0.0, 0.0, 1.0], active=mask)


def operators_equal(a, b, *, ghosts: bool = False) -> bool:
    """Two assembled operators bit for bit (K's arrays and the unknowns; with ``ghosts`` the sides too)."""
    same = (
        np.array_equal(a.K.indptr, b.K.indptr)
        and np.array_equal(a.K.indices, b.K.indices)
        and np.array_equal(a.K.data, b.K.data)
        and np.array_equal(a.index, b.index)
    )
    return same and (not ghosts or np.array_equal(a.ghosts, b.ghosts))
