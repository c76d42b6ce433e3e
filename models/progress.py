"""Progress of long model work on stderr: a tqdm bar (count, rate and ETA) over the units of a
loop (the models a command trains, adapts or scores), and one-line messages written above it
(``tqdm.write``), so that bar and messages never garble each other.  Nothing goes to stdout,
which carries a command's result (JSON, CSV)."""
from __future__ import annotations

import sys

from tqdm.auto import tqdm


def logger(command: str, enabled: bool):
    """``log(msg)``: ``[command] msg`` on stderr when ``enabled``, else nothing."""
    if not enabled:
        return lambda msg: None
    return lambda msg: tqdm.write(f"[{command}] {msg}", file=sys.stderr)


#: A bar appears only after this many seconds [s]: a command refused at once on its input prints
#: its one-line error and nothing else.
BAR_DELAY_S = 1.0


def bar(units, command: str, unit: str, enabled: bool):
    """A tqdm bar over ``units`` (a sized iterable) on stderr, or the bare iteration when not ``enabled``."""
    return tqdm(units, desc=command, unit=unit, disable=not enabled, file=sys.stderr, dynamic_ncols=True,
                delay=BAR_DELAY_S)
