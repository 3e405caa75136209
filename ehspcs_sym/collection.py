"""Cyclic garbage collection paused while a pipeline stage builds its expressions.

A derivation allocates sympy objects by the hundred thousand and frees
almost none of them until it returns.  Python's cyclic collector runs after
every few hundred allocations and, in its oldest generation, walks every
live object: on a model of 40 000 states that walk is a quarter of the
derivation's time and grows faster than the model.  The stages create
almost no reference cycles (a few hundred objects are left for the
collector after a 10 000-state derivation), so pausing the collector for
the duration of a stage costs no memory to speak of; it is re-enabled, if it
was enabled, however the stage ends.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager

__all__ = ["paused_collection"]


@contextmanager
def paused_collection() -> Iterator[None]:
    """Disable :mod:`gc` inside the block (or decorated function), restoring its previous state after.

    Nested uses are harmless: only the outermost one re-enables the collector.
    """
    enabled = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if enabled:
            gc.enable()
