"""Work split into pieces: a generator that yields between them, run here to its end."""

from __future__ import annotations

from collections.abc import Generator


def run_pieces(pieces: Generator[None, None, object]):
    """Run a generator of pieces of work to its end; return what it returns."""
    while True:
        try:
            next(pieces)
        except StopIteration as done:
            return done.value
