"""Exceptions with messages that name the offending field and its allowed range."""


class FaultgenError(Exception):
    """Base class: every error faultgen raises on purpose (the CLI prints these without a traceback)."""


class ParameterError(FaultgenError, ValueError):
    """A parameter is outside its allowed range. The message names the field."""

    def __init__(self, field: str, value, allowed: str):
        self.field, self.value, self.allowed = field, value, allowed
        super().__init__(f"{field} = {value!r} is invalid: {allowed}")


class SimulationError(FaultgenError, RuntimeError):
    """The integration diverged or could not meet its tolerance."""


def check_range(field: str, value, lo=None, hi=None, lo_open=False, hi_open=False):
    """Raise ParameterError unless lo <(=) value <(=) hi. Returns float(value)."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise ParameterError(field, value, "must be a number") from None
    if v != v:
        raise ParameterError(field, value, "must not be NaN")
    bad = False
    if lo is not None:
        bad |= (v <= lo) if lo_open else (v < lo)
    if hi is not None:
        bad |= (v >= hi) if hi_open else (v > hi)
    if bad:
        left = "" if lo is None else (f"> {lo}" if lo_open else f">= {lo}")
        right = "" if hi is None else (f"< {hi}" if hi_open else f"<= {hi}")
        rng = " and ".join(s for s in (left, right) if s)
        raise ParameterError(field, value, f"must be {rng}")
    return v


def check_span(field: str, value) -> tuple[float, float]:
    """Raise ParameterError unless ``value`` is two fractions 0 <= start < stop <= 1 (a part of a
    recording). Returns (start, stop) as floats."""
    try:
        ok = len(value) == 2 and not any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value)
    except TypeError:
        ok = False
    if not ok or not 0.0 <= value[0] < value[1] <= 1.0:
        raise ParameterError(field, value, "must be [start, stop] fractions with 0 <= start < stop <= 1")
    return float(value[0]), float(value[1])
