"""proxygrid benchmarks: run from the project root, for example ``python -m benchmarks.solver_step``."""
