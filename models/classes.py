"""Class lists of a classification task and the class of a row.

The classes come from the data: a dataset manifest may declare ``"classes"`` (fault names of
:mod:`faultgen.io.schema`, e.g. ``["healthy", "outer", "inner", "ball"]``); without one the task is
the binary healthy-vs-outer one (:data:`DEFAULT_CLASSES`).  A row belongs to class ``k`` when its
``fault`` names ``classes[k]``; a row without a ``fault`` name falls back to its integer ``label``
as an index into the list (0 healthy, 1 outer in the binary task).  Rows of no listed class get -1
(e.g. CWRU inner-race files in the binary task: "other").
"""
from __future__ import annotations

import math

from faultgen.errors import FaultgenError, ParameterError

DEFAULT_CLASSES = ("healthy", "outer")
HEALTHY = "healthy"


def check_classes(classes, field: str = "classes") -> tuple:
    """``classes`` as a tuple of at least two distinct non-empty names (ParameterError otherwise)."""
    if isinstance(classes, str) or not hasattr(classes, "__iter__"):
        raise ParameterError(field, classes, "must be a list of at least two class names")
    out = tuple(classes)
    if len(out) < 2 or not all(isinstance(c, str) and c.strip() for c in out) or len(set(out)) != len(out):
        raise ParameterError(field, classes, "must be a list of at least two distinct non-empty class names")
    return out


def manifest_classes(manifest: dict | None) -> tuple:
    """The manifest's ``classes`` (validated), else :data:`DEFAULT_CLASSES`."""
    c = (manifest or {}).get("classes")
    if c is None:
        return DEFAULT_CLASSES
    try:
        return check_classes(c, "manifest classes")
    except ParameterError as e:
        raise FaultgenError(str(e)) from None


def class_index(row, classes) -> int:
    """Index of the row's class in ``classes`` (see module doc), -1 when it is none of them."""
    fault = row.get("fault")
    if isinstance(fault, str) and fault:
        return classes.index(fault) if fault in classes else -1
    lab = row.get("label")
    try:
        lab = float(lab)
    except (TypeError, ValueError):
        return -1
    if not math.isfinite(lab) or lab != int(lab) or not 0 <= lab < len(classes):
        return -1
    return int(lab)
