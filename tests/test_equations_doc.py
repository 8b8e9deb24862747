"""docs/equations.md is the index the code's ``:implements:`` lines give, and it is whole:
each of Eqs. 1-22 and each table the code uses has exactly one implementation, and every
implementation it names exists."""

import importlib

import pytest

from stewart_apc.cli.equations import DOC, EQUATIONS, implementations, references, render


def test_the_index_is_current():
    assert DOC.read_text() == render(implementations()), (
        "docs/equations.md is stale: run python -m stewart_apc.cli.equations"
    )


@pytest.mark.parametrize("number", sorted(EQUATIONS))
def test_each_equation_has_exactly_one_implementation(number):
    found = [i.name for i in implementations() if (i.kind, i.number) == ("Eq", number)]
    assert len(found) == 1, f"Eq. {number}: {found or 'no implementation'}"


def test_each_table_has_at_most_one_implementation():
    found = [(i.kind, i.number) for i in implementations() if i.kind == "Table"]
    assert len(found) == len(set(found))
    assert {n for _, n in found} >= {5, 6, 7}


def test_every_named_implementation_exists():
    for impl in implementations():
        parts = impl.name.split(".")
        for cut in range(len(parts) - 1, 0, -1):
            try:
                target = importlib.import_module(".".join(parts[:cut]))
            except ModuleNotFoundError:
                continue
            for attr in parts[cut:]:
                target = getattr(target, attr)
            break
        else:
            pytest.fail(f"{impl.name}: no such module")


def test_references_read_ranges_and_lists():
    assert list(references("Eqs. 19-21, Table 5")) == [
        ("Eq", 19),
        ("Eq", 20),
        ("Eq", 21),
        ("Table", 5),
    ]
    assert list(references("Eq. 4, 5")) == [("Eq", 4), ("Eq", 5)]
