"""Result files are written whole or not at all."""

import pytest

from drake_hand.output import write_csv_atomic, write_text_atomic


def test_atomic_write_replaces_whole_file(tmp_path):
    target = write_text_atomic(tmp_path / "sub" / "a.txt", "first")
    write_text_atomic(target, "second")
    assert target.read_text() == "second"
    assert sorted(p.name for p in target.parent.iterdir()) == ["a.txt"]


def test_failed_write_leaves_old_file_and_no_fragment(tmp_path):
    target = write_text_atomic(tmp_path / "a.txt", "kept")
    with pytest.raises(TypeError):
        write_text_atomic(target, 42)  # type: ignore[arg-type]
    assert target.read_text() == "kept"
    assert [p.name for p in tmp_path.iterdir()] == ["a.txt"]


def test_csv_rows(tmp_path):
    path = write_csv_atomic(tmp_path / "t.csv", [{"a": 1, "b": 2.5}, {"a": 3, "b": -1}])
    assert path.read_text().splitlines() == ["a,b", "1,2.5", "3,-1"]
