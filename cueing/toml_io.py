"""Frozen parameter dataclasses to and from TOML, with errors that name the file and the key.

Every parameter set of the toolkit (washout channels, cost weights, MPC weights) is a frozen
dataclass of floats and nested dataclasses; this module is the one place that maps them to TOML
tables and back. Unknown keys are errors (a typo must not silently fall back to a default).
"""

from __future__ import annotations

import dataclasses
import math
import sys
from pathlib import Path
from typing import get_type_hints

import tomli_w

from cueing.errors import InputError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


def to_dict(params) -> dict:
    """Nested dict of a (nested) parameter dataclass; floats stay floats."""
    out = {}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        out[f.name] = to_dict(value) if dataclasses.is_dataclass(value) else value
    return out


def from_dict(cls, data, where: str = ""):
    """Build ``cls`` from a nested dict, filling absent keys with the defaults.

    Parameters
    ----------
    cls : type
        A (frozen) dataclass whose fields are numbers, strings, bools, tuples of numbers or nested
        dataclasses.
    data : dict
    where : str
        Prefix for error messages (file name and enclosing table).
    """
    if not isinstance(data, dict):
        raise InputError(f"{where or cls.__name__}: expected a table, got {type(data).__name__}")
    hints = get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls) if f.init}
    unknown = sorted(set(data) - names)
    if unknown:
        raise InputError(f"{where}{unknown[0]}: unknown key; expected one of {sorted(names)}")
    kwargs = {}
    for name, value in data.items():
        kind = hints.get(name)
        for v in value if isinstance(value, (list, tuple)) else (value,):
            if isinstance(v, int) and not isinstance(v, bool) and abs(v) > sys.float_info.max:  # TOML's ints have no bound
                digits = math.floor(v.bit_length() * math.log10(2)) + 1
                raise InputError(f"{where}{name}: expected a number a float holds, got an integer of about {digits} "
                                 "digits")
        if dataclasses.is_dataclass(kind):
            kwargs[name] = from_dict(kind, value, f"{where}{name}.")
        elif kind is tuple and isinstance(value, (list, tuple)):  # a tuple of numbers (an array field)
            if any(isinstance(v, bool) or not isinstance(v, (int, float)) for v in value):
                raise InputError(f"{where}{name}: expected an array of numbers, got {value!r}")
            kwargs[name] = tuple(float(v) for v in value)
        elif isinstance(value, bool) or not isinstance(value, (int, float, str)):
            if kind is bool and isinstance(value, bool):
                kwargs[name] = value
            else:
                raise InputError(f"{where}{name}: expected a number, got {value!r}")
        else:
            kwargs[name] = float(value) if isinstance(value, int) and kind in (float, "float") else value
    try:
        return cls(**kwargs)
    except InputError as error:
        raise InputError(f"{where}{error}") from None


def write(path, params, comment: str = "") -> Path:
    """Write ``params`` as TOML to ``path``, after ``comment``'s lines as TOML comments; returns the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    # TOML's comments take no control character but the tab (a platform's name may hold one).
    printable = "".join(c if c == "\t" or c == "\n" or (c >= " " and c != "\x7f") else "?" for c in comment)
    header = "".join(f"# {line}\n" for line in printable.splitlines())
    path.write_text(header + tomli_w.dumps(to_dict(params)))
    return path


def read(cls, path):
    """Read a ``cls`` from the TOML file ``path``; errors name the file and the key."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8-sig"))  # TOML is UTF-8; a byte-order mark is skipped
    except FileNotFoundError:
        raise InputError(f"{path}: no such parameter file") from None
    except ValueError as error:  # TOMLDecodeError, or an integer of more digits than Python converts (4300)
        raise InputError(f"{path}: not valid TOML ({error})") from None
    return from_dict(cls, data, f"{path}: ")


class TomlParams:
    """Mixin for parameter dataclasses: ``to_toml``/``from_toml`` and ``to_dict``/``from_dict``.

    Absent keys keep their defaults, unknown keys are errors naming the file and the key.
    """

    def to_toml(self, path) -> Path:
        """Write to a TOML file (nested dataclasses become tables)."""
        return write(path, self)

    @classmethod
    def from_toml(cls, path):
        """Read from a TOML file."""
        return read(cls, path)

    def to_dict(self) -> dict:
        return to_dict(self)

    @classmethod
    def from_dict(cls, data: dict):
        return from_dict(cls, data)
