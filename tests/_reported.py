"""Warnings a test expects: each one looked at, none left for the suite's summary."""

from __future__ import annotations

import warnings
from contextlib import contextmanager
from typing import Iterator

from proxygrid import ProxygridWarning
from proxygrid._warn import key_of


@contextmanager
def warned_as_reported(report) -> Iterator[None]:
    """Assert that the block warns exactly what ``report`` (a DeformReport, filled in the block) notes:
    one ProxygridWarning per condition, its first message, in order; and nothing else."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        yield
    assert [(w.category, str(w.message)) for w in caught] == [(ProxygridWarning, m) for m in said_once(report.warnings)]


def said_once(notes) -> list[str]:
    """The first message of each condition among ``notes`` (a report's warnings), in order: what is
    warned once per call or per scene."""
    first_of_each: dict[str, str] = {}
    for message in notes:
        first_of_each.setdefault(key_of(message), str(message))
    return list(first_of_each.values())
