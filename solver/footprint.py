"""What a grid's solve needs in memory and time, estimated before anything is allocated, and what the
process may still allocate.

The estimates are upper bounds measured on this package's own operators (docs/benchmarks.md,
"Footprint"): a sparse LU of the 13-point operator on an (M, N) grid with ``a`` unknowns, numbered
i * N + j, has its fill inside the band of half-width 2 N + 2; SuperLU's (minimum-degree ordering)
stays below ``a (2 N + 2)`` entries, and its peak while factorizing, workspace included, below
``FACTOR_BYTES_PER_ENTRY`` bytes an entry. A banded factorization keeps the band itself:
``a (bw + 1)`` entries (Cholesky) or ``a (3 bw + 1)`` (LU with partial pivoting), bw = 2 N + 2.

Memory available to the process (`available_memory`): the smallest of the cgroup's limit less its
usage (v2 ``memory.max``, v1 ``memory.limit_in_bytes``), the kernel's ``MemAvailable`` and, when
``RLIMIT_AS`` is set, that limit less the address space in use.

Only numpy and the standard library are imported.
"""

from __future__ import annotations

import resource
from pathlib import Path
from typing import Any, Literal, NamedTuple

import numpy as np

from ._errors import SolverError

__all__ = [
    "FactorMethod",
    "SolverMemoryError",
    "available_memory",
    "bandwidth",
    "check_factorization",
    "check_fits",
    "grid_bandwidth",
    "factor_bytes",
    "factor_entries",
    "solve_bytes",
    "substep_seconds",
]

FactorMethod = Literal["superlu", "banded-cholesky", "banded-lu"]
#: Bytes per stored entry of a factorization at its peak (value, index and workspace; SuperLU was
#: measured at 9 to 14 on grids of 129 to 257 nodes a side).
FACTOR_BYTES_PER_ENTRY = 16
#: Bytes per unknown of the operator and the system matrix (up to 25 entries a row for a metric with
#: shear, value and index, in CSR and the CSC copy the factorization takes), and of the state.
OPERATOR_BYTES_PER_UNKNOWN = 25 * 12 * 3
STATE_BYTES_PER_UNKNOWN_COMPONENT = 8 * 10
#: Seconds per factorization entry and component of one substep's triangular solves (0.89 ms for a
#: 65 x 65 x 3 step with 4e5 entries, docs/benchmarks.md, "Headline figures"; rounded up).
SECONDS_PER_ENTRY_COMPONENT = 1.0e-9

_CGROUP_V2 = Path("/sys/fs/cgroup")
_CGROUP_V1 = Path("/sys/fs/cgroup/memory")


class SolverMemoryError(SolverError, MemoryError):
    """A grid whose solve would need more memory than the process may allocate (said before it is
    allocated): the message names the grid, the estimate and what is available."""


class Available(NamedTuple):
    """Bytes the process may still allocate, and what sets the limit ("cgroup", "RAM", "RLIMIT_AS")."""

    bytes: int
    source: str


def _read_int(path: Path) -> int | None:
    try:
        text = path.read_text().split()[0]
    except (OSError, IndexError):
        return None
    return None if text == "max" else int(text) if text.isdigit() else None


def _meminfo(key: str) -> int | None:
    try:
        with open("/proc/meminfo") as fh:
            for line in fh:
                if line.startswith(key + ":"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return None


def _address_space_used() -> int:
    try:
        with open("/proc/self/status") as fh:
            for line in fh:
                if line.startswith("VmSize:"):
                    return int(line.split()[1]) * 1024
    except OSError:
        pass
    return 0


def _cgroup_headroom() -> int | None:
    for limit_file, usage_file in ((_CGROUP_V2 / "memory.max", _CGROUP_V2 / "memory.current"),
                                   (_CGROUP_V1 / "memory.limit_in_bytes", _CGROUP_V1 / "memory.usage_in_bytes")):
        limit = _read_int(limit_file)
        if limit is not None and limit < 1 << 60:  # v1 writes "no limit" as about 2^63
            return max(0, limit - (_read_int(usage_file) or 0))
    return None


def available_memory() -> Available:
    """What the process may still allocate: the least of the cgroup's headroom, MemAvailable and
    RLIMIT_AS less the address space in use (each where the system has it)."""
    found: list[tuple[int, str]] = []
    cgroup = _cgroup_headroom()
    if cgroup is not None:
        found.append((cgroup, "cgroup"))
    ram = _meminfo("MemAvailable")
    if ram is not None:
        found.append((ram, "RAM"))
    soft, _ = resource.getrlimit(resource.RLIMIT_AS)
    if soft != resource.RLIM_INFINITY:
        found.append((max(0, soft - _address_space_used()), "RLIMIT_AS"))
    if not found:
        return Available(1 << 62, "unknown")
    return Available(*min(found))


def grid_bandwidth(columns: int) -> int:
    """The half-bandwidth of the 13-point system on a grid of ``columns`` nodes a row, unknowns
    numbered i * N + j: two rows of the grid and two nodes."""
    return 2 * int(columns) + 2


def bandwidth(a: Any) -> int:
    """The half-bandwidth max |i - j| of a sparse matrix's stored entries."""
    coo = a.tocoo()
    return int(np.abs(coo.row.astype(np.int64) - coo.col).max()) if coo.nnz else 0


def factor_entries(unknowns: int, bw: int, method: FactorMethod = "superlu") -> int:
    """Upper bound of the entries a factorization of the 13-point system stores: ``unknowns`` rows
    of half-bandwidth ``bw`` (`grid_bandwidth`)."""
    per_row = {"superlu": bw, "banded-cholesky": bw + 1, "banded-lu": 3 * bw + 1}
    if method not in per_row:
        raise SolverError(f"method={method!r}: expected one of {tuple(per_row)}")
    return int(unknowns) * int(per_row[method])


def factor_bytes(unknowns: int, bw: int, method: FactorMethod = "superlu") -> int:
    """Peak bytes of one factorization (`factor_entries` times ``FACTOR_BYTES_PER_ENTRY``; a banded
    one stores plain float64, 8 bytes an entry)."""
    per = FACTOR_BYTES_PER_ENTRY if method == "superlu" else 8
    return factor_entries(unknowns, bw, method) * per


def solve_bytes(unknowns: int, bw: int, components: int = 3, factorizations: int = 1,
                method: FactorMethod = "superlu") -> int:
    """Bytes a stepper (or a static solve) needs: the operator and system matrices, the state, and
    ``factorizations`` factorizations of half-bandwidth ``bw``."""
    a = int(unknowns)
    return (a * OPERATOR_BYTES_PER_UNKNOWN + a * int(components) * STATE_BYTES_PER_UNKNOWN_COMPONENT
            + factorizations * factor_bytes(a, bw, method))


def substep_seconds(unknowns: int, bw: int, components: int = 3, method: FactorMethod = "superlu") -> float:
    """A rough upper bound of one substep's seconds (the triangular solves dominate)."""
    return factor_entries(unknowns, bw, method) * int(components) * SECONDS_PER_ENTRY_COMPONENT


def check_factorization(a: Any, method: FactorMethod = "superlu") -> None:
    """SolverMemoryError, before factorizing the sparse system ``a``, when its factorization would not
    fit in memory (the factorizations call this first)."""
    n = a.shape[0]
    check_fits(factor_bytes(n, bandwidth(a), method), f"factorizing a system of {n} unknowns")


def check_fits(need: int, what: str) -> None:
    """SolverMemoryError when ``need`` bytes exceed `available_memory`; ``what`` names the work."""
    have = available_memory()
    if need > have.bytes:
        raise SolverMemoryError(
            f"{what}: needs about {gib(need)}, more than the {gib(have.bytes)} available ({have.source})")


def gib(n: float) -> str:
    """Bytes as '3.4 TiB', '1.2 GiB' or '340 MiB'."""
    if n >= 2**40:
        return f"{n / 2**40:.1f} TiB"
    return f"{n / 2**30:.1f} GiB" if n >= 2**30 else f"{n / 2**20:.0f} MiB"
