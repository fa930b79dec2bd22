import pytest

from analysis import columns
from analysis.columns import RESPONSE, TEXT, Column, row
from analysis.simulate import responses


def test_every_column_is_declared_once_with_a_known_kind():
    for declared in (columns.RESPONSE, columns.PARTICIPANT):
        names = [column.name for column in declared]
        assert len(names) == len(set(names))
        assert {column.kind for column in declared} <= {columns.TEXT, columns.TIME, columns.INTEGER, columns.NUMBER,
                                                       columns.BOOLEAN, columns.COUNT}
    assert columns.OPTIONAL_COLUMNS == [c.name for c in RESPONSE if c.optional]
    assert "media_requested_at" in columns.OPTIONAL_COLUMNS and "chose_target" not in columns.OPTIONAL_COLUMNS


def test_a_row_must_match_its_columns_exactly():
    declared = (Column("a", TEXT), Column("b", TEXT))
    assert list(row(declared, {"b": 2, "a": 1})) == ["a", "b"]
    with pytest.raises(ValueError, match="no value for b; no column for c"):
        row(declared, {"a": 1, "c": 3})


def test_a_new_column_without_a_simulated_value_stops_the_simulator(monkeypatch):
    monkeypatch.setattr(columns, "RESPONSE", RESPONSE + (Column("new_column", TEXT, optional=True),))
    with pytest.raises(ValueError, match="no value for the export's column.s. new_column"):
        responses(4, 3, 0.5, 0.5)
    monkeypatch.setattr(columns, "RESPONSE", RESPONSE + (Column("new_column", TEXT, optional=True, simulated="x"),))
    assert (responses(4, 3, 0.5, 0.5).new_column == "x").all()
