"""What the report says, tied to the data it says it about.

Every sentence of the study report that states a result is a *claim*: a
template whose named parts are filled from the data files written beside the
report, never typed in. A part is one of

* `Quote`: a value, the result of an *expression* over those files, formatted;
* `Verdict`: words chosen by comparing two expressions ("larger" or "not
  larger"), so that a comparison is a computed predicate;
* `Text`: words that are not results (a model name, a reduction's name).

An expression is plain JSON, so the record can be re-evaluated by anyone:

* ``{"source": "sweep.json", "at": [6, "force_N"]}``: the value in a file
  (JSON keys and list indices in order);
* ``{"const": 1000.0}``: a number of the method (a unit factor, a tolerance);
* ``{"op": NAME, "args": [...]}``: an operation on evaluated arguments,
  with NAME one of `OPERATIONS`.

`Facts` loads the files as written (read back from disk, so the report quotes
exactly what a reader finds there), evaluates expressions, and makes the parts;
`drake_hand.report.document.Report` renders a claim and keeps its record, which
the study writes as ``claims.json``. A test re-evaluates every record against
the files with an evaluator of its own.

Formats: a Python format spec (``".3g"``, ``".0%"``, ``"d"``), ``"label"``
for a contact set (``[2, 6, 7]`` -> ``{2,6,7}``) or ``"pct"`` for a relative
error as a percentage (`percent`: 0.101 -> "10 %", 43.85 -> "4,385 %").
"""

from __future__ import annotations

import dataclasses
import json
import math
import operator
from pathlib import Path

import numpy as np

from drake_hand.errors import DrakeHandError
from drake_hand.output import contact_label

Expression = dict

COMPARISONS = {"<": operator.lt, "<=": operator.le, ">": operator.gt, ">=": operator.ge,
               "==": operator.eq, "!=": operator.ne}


def ref(source: str, *at) -> Expression:
    """The value at key path ``at`` of data file ``source``."""
    return {"source": source, "at": list(at)}


def const(value) -> Expression:
    return {"const": value}


def op(name: str, *args: Expression) -> Expression:
    if name not in OPERATIONS:
        raise DrakeHandError(f"internal error: unknown claim operation {name!r}")
    return {"op": name, "args": list(args)}


def _many(values: list) -> list:
    """The arguments of an n-ary operation: one list argument stands for its elements."""
    return list(values[0]) if len(values) == 1 and isinstance(values[0], list) else values


def _ranks(values: list, rel: float) -> list[int]:
    """Competition ranks, largest first: 1 + the number of values larger by more than rel * max|v|."""
    tolerance = rel * max((abs(v) for v in values), default=0.0)
    return [1 + sum(1 for w in values if w - v > tolerance) for v in values]


def _same_order(a: list, b: list) -> bool:
    """Every pair ordered alike (or tied alike) in both lists."""
    def sign(v):
        return (v > 0) - (v < 0)
    return all(sign(a[j] - a[i]) == sign(b[j] - b[i]) for i in range(len(a)) for j in range(i + 1, len(a)))


def _mask(rows) -> np.ndarray:
    """A stable mask written as strings of 0/1 (one per grid row)."""
    return np.array([[c == "1" for c in row] for row in rows], dtype=bool)


OPERATIONS = {
    "min": lambda *v: min(_many(list(v))),
    "max": lambda *v: max(_many(list(v))),
    "sum": lambda *v: sum(_many(list(v))),
    "mean": lambda *v: float(np.mean(_many(list(v)))),
    "median": lambda *v: float(np.median(_many(list(v)))),
    "len": lambda v: len(v),
    "add": operator.add,
    "sub": operator.sub,
    "mul": operator.mul,
    "div": operator.truediv,
    "abs": abs,
    "not": lambda v: np.logical_not(v),
    "and": lambda a, b: np.logical_and(a, b),
    "count": lambda *v: int(np.sum(_many(list(v)))),
    "mask": _mask,
    "argmax": lambda *v: int(np.argmax(_many(list(v)))),
    "pick": lambda index, *v: _many(list(v))[index],
    "all": lambda *v: bool(all(_many(list(v)))),
    "any": lambda *v: bool(any(_many(list(v)))),
    "eq": lambda a, b: a == b,
    "lt": lambda a, b: bool(a < b),
    "le": lambda a, b: bool(a <= b),
    "gt": lambda a, b: bool(a > b),
    "ge": lambda a, b: bool(a >= b),
    "if": lambda condition, a, b: a if condition else b,
    "list": lambda *v: list(v),
    "field": lambda rows, key: [row[key] for row in rows],
    "lengths": lambda rows: [len(row) for row in rows],
    "select": lambda values, keep: [v for v, k in zip(values, keep) if k],
    "count_eq": lambda values, value: sum(1 for v in values if v == value),
    "count_contains": lambda rows, value: sum(1 for row in rows if value in row),
    "join": lambda values, separator: separator.join(str(v) for v in values),
    "nz": lambda v: 0.0 if v is None else v,
    "concat": lambda *v: [x for values in v for x in values],
    "removesuffix": lambda text, suffix: text.removesuffix(suffix),
    "ranks": _ranks,
    "same_order": _same_order,
}


def percent(fraction: float) -> str:
    """A fraction as a percentage people read: 0.101 -> "10 %", 43.85 -> "4,385 %", 1.1e-14 -> "1.1e-12 %"
    (a no-break space before the sign, so that a line never starts with it)."""
    value = 100.0 * fraction
    if abs(value) >= 10 or value == 0:
        return f"{value:,.0f}\u00a0%"
    if abs(value) >= 0.1:
        return f"{value:.2g}\u00a0%"
    return f"{value:.1e}\u00a0%"


def format_value(value, fmt: str) -> str:
    if fmt == "label":
        return contact_label(value)
    if fmt == "pct":
        return percent(value)
    if isinstance(value, float) and not math.isfinite(value):
        raise DrakeHandError(f"internal error: a claim quotes {value}")
    return format(value, fmt)


@dataclasses.dataclass(frozen=True)
class Quote:
    value: object
    text: str
    expression: Expression
    fmt: str

    def record(self) -> dict:
        return {"kind": "quote", "value": _plain(self.value), "text": self.text, "expression": self.expression,
                "format": self.fmt}


@dataclasses.dataclass(frozen=True)
class Verdict:
    holds: bool
    text: str
    left: Expression
    comparison: str
    right: Expression
    if_true: str
    if_false: str

    def __bool__(self) -> bool:
        return self.holds

    def record(self) -> dict:
        return {"kind": "verdict", "holds": self.holds, "text": self.text, "left": self.left,
                "comparison": self.comparison, "right": self.right, "if_true": self.if_true,
                "if_false": self.if_false}


@dataclasses.dataclass(frozen=True)
class Text:
    text: str

    def record(self) -> dict:
        return {"kind": "text", "text": self.text}


def _plain(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    return value


class Facts:
    """The data files of one report folder, and the parts of claims made from them."""

    def __init__(self, folder: str | Path):
        self.folder = Path(folder)
        self.data: dict[str, object] = {}

    def load(self, name: str) -> object:
        """Reads a JSON file of the folder back (call it after writing the file)."""
        self.data[name] = json.loads((self.folder / name).read_text())
        return self.data[name]

    def evaluate(self, expression: Expression):
        if "const" in expression:
            return expression["const"]
        if "source" in expression:
            if expression["source"] not in self.data:
                raise DrakeHandError(f"internal error: claim source {expression['source']} not loaded")
            value = self.data[expression["source"]]
            for key in expression["at"]:
                value = value[key]
            return value
        return OPERATIONS[expression["op"]](*(self.evaluate(arg) for arg in expression["args"]))

    def quote(self, expression: Expression, fmt: str = ".3g") -> Quote:
        value = _plain(self.evaluate(expression))
        return Quote(value, format_value(value, fmt), expression, fmt)

    def verdict(self, left: Expression, comparison: str, right: Expression, if_true: str,
                if_false: str) -> Verdict:
        holds = bool(COMPARISONS[comparison](self.evaluate(left), self.evaluate(right)))
        return Verdict(holds, if_true if holds else if_false, left, comparison, right, if_true, if_false)

    def value(self, expression: Expression):
        """The plain value of an expression (to choose what to say next)."""
        return _plain(self.evaluate(expression))
