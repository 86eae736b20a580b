"""The error the solver package raises for bad input."""


class SolverError(ValueError):
    """Bad input to the solver: the message names the argument, its value and the rule it breaks."""
