"""Class lists of a classification task and the class of a row.

The classes come from the data: a dataset manifest may declare ``"classes"`` (fault names of
:mod:`faultgen.io.schema`, e.g. ``["healthy", "outer", "inner", "ball"]``); without one the task is
the binary healthy-vs-outer one (:data:`DEFAULT_CLASSES`).  A row belongs to class ``k`` when its
``fault`` names ``classes[k]``; a row without a ``fault`` name falls back to its integer ``label``
as an index into the list (0 healthy, 1 outer in the binary task).  Rows of no listed class get -1
(e.g. CWRU inner-race files in the binary task: "other").

**Multi-label view** (:func:`resolve_mode`): when a class is combined (``inner+outer``) a task is
trained multi-label by default: the targets are multi-hot over the class list's fault kinds
(:func:`fault_kinds`, the order of :data:`faultgen.parameters.FAULT_KINDS`; healthy = all zeros),
one probability per kind, and a prediction decodes to a class name with :func:`decode` (each kind
on when its probability > :data:`KIND_THRESHOLD`).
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


# -- multi-label view -------------------------------------------------------------------------------
#: Training modes a model folder may record (``config.json`` ``mode``; absent = multiclass).
MULTICLASS, MULTILABEL = "multiclass", "multilabel"
MODES = (MULTICLASS, MULTILABEL)
#: Per-kind decision threshold of a multi-label model: kind present when its probability > 0.5.
KIND_THRESHOLD = 0.5


def is_combined(name: str) -> bool:
    """True for a combined class such as ``inner+outer``."""
    return "+" in name


def class_kinds(name: str) -> frozenset:
    """The fault kinds of a class name: ``healthy`` -> {}, ``inner+outer`` -> {inner, outer}."""
    return frozenset() if name == HEALTHY else frozenset(name.split("+"))


def fault_kinds(classes) -> tuple:
    """The fault kinds of a class list in :data:`faultgen.parameters.FAULT_KINDS` order (as
    :attr:`faultgen.dataset.recipe.Recipe.fault_kinds`); ParameterError for a class that is neither
    ``healthy`` nor a ``+``-joined combination of known kinds."""
    from faultgen.parameters import FAULT_KINDS

    present = set()
    for c in classes:
        ks = class_kinds(c)
        if any(k not in FAULT_KINDS for k in ks) or (c != HEALTHY and not ks):
            raise ParameterError("classes", c, f"multi-label classes must be '{HEALTHY}' or '+'-joined fault "
                                 f"kinds of {list(FAULT_KINDS)}")
        present |= ks
    return tuple(k for k in FAULT_KINDS if k in present)


def resolve_mode(classes, multi_label: bool | None = None) -> str:
    """:data:`MULTILABEL` when ``multi_label`` is True, or when it is None (automatic) and a class is
    combined; else :data:`MULTICLASS`.  Multi-label needs at least one fault kind."""
    if multi_label is not None and not isinstance(multi_label, (bool,)):
        raise ParameterError("multi_label", multi_label, "must be true, false or None (automatic)")
    combined = any(is_combined(c) for c in classes)
    mode = MULTILABEL if (multi_label or (multi_label is None and combined)) else MULTICLASS
    if mode == MULTILABEL and not fault_kinds(classes):
        raise ParameterError("classes", list(classes), "multi-label training needs at least one fault kind")
    return mode


def kind_matrix(classes, kinds) -> "np.ndarray":
    """[n_classes, n_kinds] 0/1: row k = the multi-hot vector of ``classes[k]`` over ``kinds``."""
    import numpy as np

    return np.array([[int(k in class_kinds(c)) for k in kinds] for c in classes], dtype=np.int64).reshape(
        len(classes), len(kinds))


def multi_hot(labels, classes, kinds) -> "np.ndarray":
    """[n, n_kinds] 0/1 targets of class indices ``labels`` (all >= 0)."""
    import numpy as np

    return kind_matrix(classes, kinds)[np.asarray(labels, dtype=np.int64)]


def decode(indicator, kinds) -> "np.ndarray":
    """Class names of a [n, n_kinds] 0/1 indicator: ``healthy`` when no kind is on, else the kinds
    on, sorted and ``+``-joined (``inner+outer``) — the class-name convention of the recipes."""
    import numpy as np

    Y = np.asarray(indicator).astype(bool).reshape(-1, len(kinds))
    names = [HEALTHY if not row.any() else "+".join(sorted(k for k, on in zip(kinds, row) if on)) for row in Y]
    return np.asarray(names, dtype=object)
