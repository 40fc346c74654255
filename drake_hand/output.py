"""Writing result files: whole or not at all.

Every file drake-hand writes goes through `write_text_atomic` (or
`save_figure_atomic` for figures): the content is written to a temporary file
in the same folder, flushed to disk and renamed over the target, so an
interrupted run never leaves a half-written file behind.
"""

from __future__ import annotations

import csv
import io
import json
import os
import tempfile
from collections.abc import Mapping, Sequence
from pathlib import Path

from drake_hand.errors import DrakeHandError


def human_parameter(name: str, value: float) -> str:
    """``"r1 [m]", 0.00345`` -> ``"r1 = 3.45 mm"``: SI values shown in the units people read."""
    if name.endswith(" [m]"):
        return f"{name[:-4]} = {1e3 * value:.3g} mm"
    return f"{name} = {value:.3g}"


def contact_label(links) -> str:
    """The label of a contact set for people and files: (2, 6, 7) -> "{2,6,7}", () -> "{}"."""
    return "{" + ",".join(str(int(link)) for link in links) + "}"


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_atomic(target: Path, write) -> Path:
    """Runs ``write(temporary_path)``, then renames the result over ``target``."""
    target.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.", suffix=".part")
    os.close(handle)
    try:
        write(temporary)
        with open(temporary, "rb") as stream:
            os.fsync(stream.fileno())
        os.chmod(temporary, 0o666 & ~_umask())  # as open() would have made it, not mkstemp's 0600
        os.replace(temporary, target)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    return target


def write_text_atomic(path: str | os.PathLike, text: str) -> Path:
    """Writes ``text`` to ``path`` atomically; creates the parent folder."""
    if not isinstance(text, str):
        raise TypeError(f"text must be a str, got {type(text).__name__}")

    def write(temporary: str) -> None:
        with open(temporary, "w", encoding="utf-8", newline="") as stream:
            stream.write(text)

    return _write_atomic(Path(path), write)


def save_figure_atomic(figure, path: str | os.PathLike, dpi: int = 110) -> Path:
    """Saves a matplotlib figure as PNG atomically and closes it, whatever happens."""
    import matplotlib.pyplot as plt

    try:
        return _write_atomic(Path(path), lambda temporary: figure.savefig(temporary, dpi=dpi, format="png"))
    finally:
        plt.close(figure)


def write_json_atomic(path: str | os.PathLike, data) -> Path:
    """Writes ``data`` as JSON atomically; NaN or infinity is an error, never a file."""
    try:
        text = json.dumps(data, indent=1, allow_nan=False)
    except ValueError:
        raise DrakeHandError(f"internal error: a NaN or infinity would be written to {path}; "
                             "please report this input") from None
    return write_text_atomic(path, text + "\n")


def write_csv_atomic(path: str | os.PathLike, rows: Sequence[Mapping[str, object]]) -> Path:
    """Writes dict rows (same keys) as CSV with a header, atomically."""
    buffer = io.StringIO()
    if rows:
        writer = csv.DictWriter(buffer, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    return write_text_atomic(path, buffer.getvalue())
