"""docs/equations.md is the index the code's ``:implements:`` lines give, and it is whole:
each of Eqs. 1-22 and each table the code uses has exactly one implementation, and every
implementation it names exists."""

import importlib

import pytest

from tools.equations import (
    DOC,
    EQUATIONS,
    ROOT,
    TABLES,
    implementations,
    references,
    render,
)


@pytest.fixture(scope="module")
def found():
    """The ``:implements:`` lines, read once: each read parses every module of the tree."""
    return tuple(implementations())


def test_the_index_is_current(found):
    assert DOC.read_text() == render(list(found)), (
        "docs/equations.md is stale: run python tools/equations.py"
    )


@pytest.mark.slow
@pytest.mark.parametrize("number", sorted(EQUATIONS))
def test_each_equation_has_exactly_one_implementation(found, number):
    named = [i.name for i in found if (i.kind, i.number) == ("Eq", number)]
    assert len(named) == 1, f"Eq. {number}: {named or 'no implementation'}"


def test_each_table_is_held_once_in_code_or_in_the_preset_data(found):
    tables = [i for i in found if i.kind == "Table"]
    assert {i.number for i in tables} == set(TABLES)
    in_code = [i.number for i in tables if not i.path.endswith(".toml")]
    assert len(in_code) == len(set(in_code))


def test_every_named_implementation_exists(found):
    for impl in found:
        if impl.path.endswith(".toml"):
            assert (ROOT / impl.path).is_file()
            continue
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
