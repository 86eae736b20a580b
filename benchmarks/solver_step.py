"""One step of a 65 x 65 grid with 3 components: sparse (after factorization), the factorization, dense.

    python -m benchmarks.solver_step [--size 65] [--repeat 50]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from solver import Coefficients, Stepper


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def measure(size: int = 65, repeat: int = 50, dense_repeat: int = 3) -> dict[str, float]:
    h = 1.0 / (size - 1)
    c = Coefficients(b=1.0, c=2.0, d=1.0, density=1.0, damping=0.5)
    load = np.random.default_rng(0).normal(size=(size, size, 3))
    sparse = Stepper((size, size, 3), h, c, dt=1 / 240)
    factor = best_of(lambda: sparse._factorize_again(), max(3, repeat // 10))
    step = best_of(lambda: sparse.step(load), repeat)
    dense = Stepper((size, size, 3), h, c, dt=1 / 240, backend="dense")
    dense_step = best_of(lambda: dense.step(load), dense_repeat)
    return {
        "unknowns": sparse.unknowns,
        "sparse_step_ms": 1e3 * step,
        "factorization_ms": 1e3 * factor,
        "dense_step_ms": 1e3 * dense_step,
        "speedup": dense_step / step,
    }


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--size", type=int, default=65)
    parser.add_argument("--repeat", type=int, default=50)
    args = parser.parse_args(argv)
    r = measure(args.size, args.repeat)
    print(f"grid {args.size} x {args.size}, 3 components, {r['unknowns']} unknowns")
    print(f"  sparse step (factorized):  {r['sparse_step_ms']:9.3f} ms")
    print(f"  factorization:             {r['factorization_ms']:9.3f} ms")
    print(f"  dense step (thesis):       {r['dense_step_ms']:9.3f} ms")
    print(f"  dense / sparse step:       {r['speedup']:9.0f} x  (target >= 300 x)")


if __name__ == "__main__":
    main()
