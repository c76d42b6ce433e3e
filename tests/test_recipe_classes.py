"""Class lists of a recipe: exact balance, stratified splits, labels and multi-hot vectors."""
from __future__ import annotations

import collections

import pytest

from faultgen.dataset.recipe import Recipe
from faultgen.errors import ParameterError
from faultgen.parameters import FAULT_KINDS, fault_names


def _recipe(**ds):
    base = {"recordings": 101, "duration": 0.1, "window": 256}
    return Recipe.from_dict({"dataset": {**base, **ds}, "parameters": {}})


def test_binary_default_is_healthy_fraction():
    r = _recipe(healthy_fraction=0.3)
    assert r.classes == ["healthy", "outer"] and r.class_counts() == [30, 71]
    faults, _ = r.classes_and_splits()
    assert collections.Counter(faults) == {"healthy": 30, "outer": 71}


def test_weights_give_exact_counts_that_sum_to_n():
    # all four kinds only where the physics has them; the class list must name known faults
    classes = list(fault_names())[:min(4, len(fault_names()))]
    if len(classes) < 2:
        pytest.skip("fewer than two fault names")
    r = _recipe(classes=classes, class_weights=[1.0] * len(classes))
    counts = r.class_counts()
    assert sum(counts) == 101 and max(counts) - min(counts) <= 1
    faults, splits = r.classes_and_splits()
    assert collections.Counter(faults) == dict(zip(classes, counts))
    for c in classes:  # stratified: every class in every split, train share ~0.7
        sp = collections.Counter(s for f, s in zip(faults, splits) if f == c)
        assert set(sp) == {"train", "validation", "test"}
        assert sp["train"] == round(0.7 * sum(sp.values()))


def test_largest_remainder_for_uneven_weights():
    r = _recipe(recordings=10, classes=["healthy", "outer"], class_weights=[1, 2])
    assert r.class_counts() == [3, 7]


def test_labels_index_the_class_list_and_multi_hot_covers_kinds():
    r = _recipe(classes=["outer", "healthy"], class_weights=[1, 1])
    assert r.label_of("outer") == 0 and r.label_of("healthy") == 1
    assert r.fault_kinds == ["outer"] and r.multi_hot("outer") == [1] and r.multi_hot("healthy") == [0]
    assert FAULT_KINDS[0] == "outer"


@pytest.mark.parametrize("ds, field", [
    ({"classes": ["healthy"]}, "classes"),
    ({"classes": ["healthy", "healthy"]}, "classes"),
    ({"classes": ["healthy", "rust"]}, "classes"),
    ({"classes": ["healthy", "outer"], "class_weights": [1.0]}, "class_weights"),
    ({"classes": ["healthy", "outer"], "class_weights": [float("nan"), 1.0]}, "class_weights"),
    ({"classes": ["healthy", "outer"], "class_weights": [0, 0]}, "class_weights"),
    ({"class_weights": [1, 1], "healthy_fraction": 0.5}, "healthy_fraction"),
])
def test_bad_class_lists_are_one_line_errors(ds, field):
    with pytest.raises(ParameterError, match=f"dataset.{field}"):
        _recipe(**ds)


def test_overrides_keep_class_weights():
    r = _recipe(classes=["healthy", "outer"], class_weights=[1, 3]).with_overrides(recordings=8)
    assert r.class_counts() == [2, 6]
