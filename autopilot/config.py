"""Validated reading of YAML configuration (airframes, missions, gains).

Every error names the file, the dotted field and what is allowed, so a user can fix a file
from the message alone. A key given twice in one mapping is an error (PyYAML would keep the
last one silently), and a file larger than :data:`MAX_FILE_BYTES` is refused before it is
parsed. :func:`flag_number` checks command-line numbers with the same rules, for argparse.
"""

from __future__ import annotations

import argparse
import math
import os
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml

from autopilot.types import Vec3

_MISSING = object()
MAX_FILE_BYTES = 1_000_000  # bytes: the largest shipped mission is 2 kB; 1 MB parses in ~1 s


class ConfigError(ValueError):
    """A configuration file is unreadable or holds a value that is not allowed."""

    def __init__(self, source: str, field: str, message: str) -> None:
        self.source = source
        self.field = field
        self.message = message
        where = f"{source}: {field}" if field else source
        super().__init__(f"{where}: {message}")


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader refusing a key that a mapping already holds."""


def _unique_mapping(loader: _UniqueKeyLoader, node: yaml.MappingNode) -> dict:
    first_line: dict[Any, int] = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node)
        try:
            line = first_line.get(key)
        except TypeError:  # an unhashable key: construct_mapping reports it
            continue
        if line is not None:
            raise yaml.constructor.ConstructorError(
                None, None, f"duplicate key {key!r} (first on line {line + 1})",
                key_node.start_mark)
        first_line[key] = key_node.start_mark.line
    return loader.construct_mapping(node)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _unique_mapping)


def read_capped(path: str | Path, limit: int = MAX_FILE_BYTES) -> bytes:
    """A file's bytes, refused with :class:`ConfigError` when unreadable or over ``limit``."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            data = f.read(limit + 1)
    except OSError as exc:
        raise ConfigError(str(path), "", f"cannot read file ({exc.strerror})") from None
    if len(data) > limit:
        raise ConfigError(str(path), "", f"file larger than {limit} bytes (a mission or "
                                         "airframe is a few kB)")
    return data


def load_yaml(path: str | Path) -> Any:
    """Read a YAML file, turning I/O, size, syntax and duplicate-key errors into
    :class:`ConfigError`."""
    path = Path(path)
    try:
        text = read_capped(path).decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(str(path), "", f"not a UTF-8 text file (byte {exc.start})") from None
    try:
        return yaml.load(text, Loader=_UniqueKeyLoader)  # noqa: S506 - a SafeLoader subclass
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else "YAML"
        problem = getattr(exc, "problem", None) or "invalid YAML"
        raise ConfigError(str(path), where, f"invalid YAML: {problem}") from None
    except RecursionError:  # deeply nested flow collections
        raise ConfigError(str(path), "", "invalid YAML: nested too deeply") from None


class Section:
    """A YAML mapping read field by field; unknown keys are reported by :meth:`done`."""

    def __init__(self, data: Any, source: str, path: str = "") -> None:
        if data is None:
            data = {}
        if not isinstance(data, dict):
            raise ConfigError(source, path or "(top level)", "must be a mapping of key: value")
        self.data = data
        self.source = source
        self.path = path
        self._used: set[str] = set()

    def field(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def error(self, key: str, message: str) -> ConfigError:
        return ConfigError(self.source, self.field(key), message)

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default: Any = _MISSING) -> Any:
        self._used.add(key)
        if key not in self.data:
            if default is _MISSING:
                raise self.error(key, "is required")
            return default
        return self.data[key]

    def number(
        self,
        key: str,
        default: Any = _MISSING,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        positive: bool = False,
        integer: bool = False,
    ) -> float:
        if key not in self.data and default is not _MISSING:
            self._used.add(key)
            return default  # defaults are ours, not the user's: no range check
        value = self.raw(key, default)
        return check_number(self, key, value, minimum, maximum, positive, integer)

    def string(self, key: str, default: Any = _MISSING,
               choices: Sequence[str] | None = None) -> str:
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.error(key, f"must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise self.error(key, f"must be one of {', '.join(choices)}; got {value!r}")
        return value

    def boolean(self, key: str, default: Any = _MISSING) -> bool:
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, f"must be true or false, got {value!r}")
        return value

    def vector(
        self,
        key: str,
        length: int,
        default: Any = _MISSING,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        positive: bool = False,
    ) -> tuple[float, ...]:
        """A list of ``length`` numbers; a single number is broadcast to all entries."""
        value = self.raw(key, default)
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            value = [value] * length
        if not isinstance(value, (list, tuple)) or len(value) != length:
            raise self.error(key, f"must be a number or a list of {length} numbers, got {value!r}")
        return tuple(
            check_number(self, f"{key}[{i}]", v, minimum, maximum, positive, False)
            for i, v in enumerate(value)
        )

    def vector3(
        self,
        key: str,
        default: Any = _MISSING,
        *,
        minimum: float | None = None,
        maximum: float | None = None,
        positive: bool = False,
        scale: float = 1.0,
    ) -> Vec3:
        """A 3-vector (see :meth:`vector`), each entry times ``scale`` after the range checks
        (``math.pi / 180`` turns the file's degrees into radians)."""
        x, y, z = self.vector(key, 3, default, minimum=minimum, maximum=maximum,
                              positive=positive)
        return (x * scale, y * scale, z * scale) if scale != 1.0 else (x, y, z)

    def section(self, key: str, default: Any = _MISSING) -> Section:
        return Section(self.raw(key, default), self.source, self.field(key))

    def sequence(self, key: str, default: Any = _MISSING) -> list[Any]:
        value = self.raw(key, default)
        if not isinstance(value, list):
            raise self.error(key, f"must be a list, got {value!r}")
        return value

    def done(self) -> None:
        """Raise on keys that were never read: a typo must not be silently ignored."""
        unknown = [k for k in self.data if k not in self._used]
        if unknown:
            allowed = ", ".join(sorted(self._used)) or "none"
            raise self.error(str(unknown[0]), f"unknown key (allowed here: {allowed})")


def check_number(
    sec: Section,
    key: str,
    value: Any,
    minimum: float | None,
    maximum: float | None,
    positive: bool,
    integer: bool,
) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise sec.error(key, f"must be a number, got {value!r}")
    if not math.isfinite(value):
        raise sec.error(key, f"must be finite, got {value!r}")
    if integer and int(value) != value:
        raise sec.error(key, f"must be an integer, got {value!r}")
    if positive and value <= 0:
        raise sec.error(key, f"must be > 0, got {value!r}")
    if minimum is not None and value < minimum:
        raise sec.error(key, f"must be >= {minimum}, got {value!r}")
    if maximum is not None and value > maximum:
        raise sec.error(key, f"must be <= {maximum}, got {value!r}")
    return int(value) if integer else float(value)


def flag_number(minimum: float, maximum: float, *, integer: bool = False,
                exclusive_minimum: bool = False) -> Callable[[str], float]:
    """An argparse ``type=`` for a finite number within ``[minimum, maximum]``.

    argparse turns the error into ``argument --flag: ...`` and exit 2, so the message names
    the flag. ``exclusive_minimum`` makes the lower bound strict (a timeout of 0 is no
    timeout).
    """
    low = "> " if exclusive_minimum else ">= "

    def parse(text: str) -> float:
        try:
            value = int(text) if integer else float(text)
        except ValueError:
            kind = "an integer" if integer else "a number"
            raise argparse.ArgumentTypeError(f"must be {kind}, got {text!r}") from None
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
        if value < minimum or (exclusive_minimum and value == minimum) or value > maximum:
            raise argparse.ArgumentTypeError(f"must be {low}{minimum:g} and <= {maximum:g}, "
                                             f"got {text!r}")
        return value

    return parse


def env_choice(name: str, choices: Sequence[str], env: Mapping[str, str] | None = None) -> str:
    """The value of environment variable ``name``, one of ``choices`` (the first by default).

    Case and surrounding blanks are ignored; an empty value is the default.

    Raises
    ------
    ValueError
        Any other value, naming the variable and what is allowed.
    """
    env = os.environ if env is None else env
    choice = env.get(name, "").strip().lower() or choices[0]
    if choice not in choices:
        raise ValueError(f"{name}={choice!r}: expected one of {', '.join(choices)}")
    return choice
