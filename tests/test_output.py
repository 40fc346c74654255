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


def test_atomic_files_get_ordinary_permissions(tmp_path):
    import os

    mask = os.umask(0o022)
    try:
        path = write_text_atomic(tmp_path / "a.txt", "x")
    finally:
        os.umask(mask)
    assert oct(path.stat().st_mode & 0o777) == oct(0o644)


def test_failed_figure_leaves_nothing(tmp_path):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from drake_hand.output import save_figure_atomic

    figure = plt.figure()

    def broken(*args, **kwargs):
        raise RuntimeError("disk full")

    figure.savefig = broken
    with pytest.raises(RuntimeError, match="disk full"):
        save_figure_atomic(figure, tmp_path / "f.png")
    assert list(tmp_path.iterdir()) == []
    assert not plt.fignum_exists(figure.number)  # closed even so
    figure = plt.figure()
    save_figure_atomic(figure, tmp_path / "g.png")
    assert (tmp_path / "g.png").read_bytes()[:4] == b"\x89PNG"
