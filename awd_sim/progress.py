"""One progress display for every command (tqdm on stderr; silent with ``quiet`` or when stderr is no terminal).

Two ways to feed it: ``bar(fraction)`` for work whose share done is known (runs, replays), and
``bar(stage_text, n_sims)`` for work in stages (compare, diagnose, fit, loop). ``bar.close()`` clears it.
"""

from __future__ import annotations

import sys

from tqdm import tqdm

__all__ = ["Progress"]


class Progress:
    """A tqdm bar labelled ``label``: 0-100 % via ``__call__``, a stage text via :meth:`stage`."""

    def __init__(self, label: str, quiet: bool = False) -> None:
        self.enabled = not quiet and sys.stderr.isatty()
        self._bar = tqdm(
            total=100, desc=label, file=sys.stderr, disable=not self.enabled, leave=False,
            bar_format="{desc}: {percentage:5.1f} % |{bar:20}| {elapsed} {postfix}",
        )  # fmt: skip

    def __call__(self, done: float | str, n_sims: int | None = None) -> None:
        """The share of the work done (0 to 1) or, for staged work, the stage under way (see :meth:`stage`)."""
        if isinstance(done, str):
            self.stage(done, n_sims)
        elif self.enabled:
            self._bar.n = round(100.0 * min(max(done, 0.0), 1.0), 1)
            self._bar.refresh()

    def stage(self, text: str, n_sims: int | None = None) -> None:
        """The stage under way (and how many simulations it has run)."""
        if self.enabled:
            self._bar.set_postfix_str(text + (f", {n_sims} simulations" if n_sims is not None else ""))

    def close(self) -> None:
        self._bar.close()
