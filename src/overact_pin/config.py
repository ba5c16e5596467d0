"""Strict TOML configuration: files map onto frozen dataclasses, nothing is silently ignored.

:func:`load_toml` reads a TOML file into a schema dataclass (tables map onto nested dataclass
fields). Every key must be a field of the schema — an unknown key (a typo) is a
:class:`~overact_pin.exceptions.ConfigError` that names the key, the closest valid key and the
valid keys — and every value must have the field's annotated type (``int``, ``float`` (an
integer is accepted), ``str``, ``bool``, ``X | None``, ``Literal[...]``, ``list[T]``,
``tuple[T, ...]``, ``dict[str, T]``, nested dataclasses). Missing keys take the schema's
defaults; the schema's own ``__post_init__`` validation errors are reported as ``ConfigError``
naming the table.

The schemas themselves (every command's tables) live in one place,
:mod:`overact_pin.pipeline.schema`; their old names here (``SuiteConfig``, ``SearchConfig``,
``GAConfig``, ``TuningConfig``, ``load_tuning_config``) still work, with a
``DeprecationWarning``.

Example
-------
>>> import dataclasses, tempfile, pathlib
>>> @dataclasses.dataclass(frozen=True)
... class Demo:
...     speed: float = 1.0
...     name: str = "x"
>>> path = pathlib.Path(tempfile.mkdtemp()) / "demo.toml"
>>> _ = path.write_text("speed = 2")
>>> load_toml(path, Demo)
Demo(speed=2.0, name='x')
>>> _ = path.write_text("sped = 2")
>>> try:
...     load_toml(path, Demo)
... except ConfigError as err:
...     print(str(err).split(": ", 1)[1])
unknown key 'sped' (did you mean 'speed'?); valid keys: speed, name
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import os
import tomllib
import types
import typing
from collections.abc import Mapping
from pathlib import Path
from typing import Any, Literal, TypeVar

from .exceptions import ConfigError, OveractError

T = TypeVar("T")

_MISSING = dataclasses.MISSING


def load_toml(path: str | os.PathLike[str], schema: type[T]) -> T:
    """Read the TOML file ``path`` into an instance of the dataclass ``schema``.

    Parameters
    ----------
    path
        The ``.toml`` file.
    schema
        A dataclass type; its fields (with type annotations and defaults) define the valid keys.

    Returns
    -------
    T
        The validated instance.

    Raises
    ------
    ConfigError
        The file is missing or not valid TOML, a key is unknown, a value has the wrong type, a
        required key is missing, or the schema rejects a value. The message names the file,
        the key and what was expected.
    """
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError as e:
        raise ConfigError(f"config file {str(p)!r} not found", path=p) from e
    except (OSError, UnicodeDecodeError) as e:
        raise ConfigError(f"cannot read config file {str(p)!r}: {e}", path=p) from e
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"{p}: invalid TOML: {e}", path=p) from e
    return from_mapping(data, schema, source=str(p))


def from_mapping(data: Mapping[str, Any], schema: type[T], *, source: str = "config") -> T:
    """Build ``schema`` from a plain mapping with the same strict checks as :func:`load_toml`.

    ``source`` prefixes the error messages (a file name).

    Example
    -------
    >>> @dataclasses.dataclass(frozen=True)
    ... class Demo:
    ...     n: int = 3
    >>> from_mapping({"n": "three"}, Demo)
    Traceback (most recent call last):
    ...
    overact_pin.exceptions.ConfigError: config: key 'n' = 'three' has type str, expected int
    """
    if not (dataclasses.is_dataclass(schema) and isinstance(schema, type)):
        raise TypeError(f"schema must be a dataclass type, got {schema!r}")
    return typing.cast(T, _build(data, schema, "", source))


def _build(data: Any, schema: type, where: str, source: str) -> Any:
    if not isinstance(data, Mapping):
        raise ConfigError(
            f"{source}: {_label(where)} = {data!r} has type {type(data).__name__}, expected a "
            f"table [{where}]", key=where, value=data,
        )
    hints = typing.get_type_hints(schema)
    fields = [f for f in dataclasses.fields(schema) if f.init]
    valid = [f.name for f in fields]
    for key in data:
        if key not in valid:
            close = difflib.get_close_matches(str(key), valid, n=1)
            hint = f" (did you mean {close[0]!r}?)" if close else ""
            table = f" in [{where}]" if where else ""
            raise ConfigError(
                f"{source}: unknown key {_dotted(where, key)!r}{hint}; valid keys{table}: "
                f"{', '.join(valid)}",
                key=_dotted(where, key), valid=valid,
            )
    kwargs: dict[str, Any] = {}
    for f in fields:
        key = _dotted(where, f.name)
        if f.name in data:
            kwargs[f.name] = _convert(data[f.name], hints[f.name], key, source)
        elif f.default is _MISSING and f.default_factory is _MISSING:
            raise ConfigError(f"{source}: missing required key {key!r}", key=key)
    try:
        return schema(**kwargs)
    except ConfigError:
        raise
    except (OveractError, ValueError, TypeError) as e:
        table = f"[{where}]" if where else "the top level"
        raise ConfigError(f"{source}: invalid value in {table}: {e}", key=where) from e


def _convert(value: Any, tp: Any, key: str, source: str) -> Any:
    """Check ``value`` against the annotation ``tp`` and convert (int → float, list → tuple)."""
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if tp is Any:
        return value
    if origin in (typing.Union, types.UnionType):
        options = [a for a in args if a is not type(None)]
        if len(options) == 1:  # X | None: TOML has no null, the key is present so it is an X
            return _convert(value, options[0], key, source)
        for arg in options:
            try:
                return _convert(value, arg, key, source)
            except ConfigError:
                continue
        raise _type_error(value, tp, key, source)
    if origin is Literal:
        if any(value == a and type(value) is type(a) for a in args):
            return value
        raise ConfigError(
            f"{source}: key {key!r} = {value!r}, expected one of {', '.join(map(repr, args))}",
            key=key, value=value, valid=list(args),
        )
    if dataclasses.is_dataclass(tp) and isinstance(tp, type):
        return _build(value, tp, key, source)
    if tp is bool:
        if isinstance(value, bool):
            return value
        raise _type_error(value, tp, key, source)
    if tp is int:
        if isinstance(value, int) and not isinstance(value, bool):
            return value
        raise _type_error(value, tp, key, source)
    if tp is float:
        if isinstance(value, (int, float)) and not isinstance(value, bool):
            return float(value)
        raise _type_error(value, tp, key, source)
    if tp is str:
        if isinstance(value, str):
            return value
        raise _type_error(value, tp, key, source)
    if origin in (list, tuple):
        if not isinstance(value, list):
            raise _type_error(value, tp, key, source)
        if origin is tuple and args and args[-1] is not Ellipsis:
            if len(value) != len(args):
                raise ConfigError(
                    f"{source}: key {key!r} = {value!r} has {len(value)} entries, expected "
                    f"{len(args)}", key=key, value=value,
                )
            return tuple(_convert(v, a, f"{key}[{i}]", source)
                         for i, (v, a) in enumerate(zip(value, args, strict=True)))
        item = args[0] if args else Any
        items = [_convert(v, item, f"{key}[{i}]", source) for i, v in enumerate(value)]
        return tuple(items) if origin is tuple else items
    if origin is dict or tp is dict:
        if not isinstance(value, Mapping):
            raise _type_error(value, tp, key, source)
        vtype = args[1] if len(args) == 2 else Any
        return {str(k): _convert(v, vtype, f"{key}.{k}", source) for k, v in value.items()}
    raise TypeError(f"config schema field {key!r} has an unsupported annotation {tp!r}")


def _type_error(value: Any, tp: Any, key: str, source: str) -> ConfigError:
    return ConfigError(
        f"{source}: key {key!r} = {value!r} has type {type(value).__name__}, expected "
        f"{_type_name(tp)}", key=key, value=value,
    )


def _type_name(tp: Any) -> str:
    origin = typing.get_origin(tp)
    args = typing.get_args(tp)
    if origin in (typing.Union, types.UnionType):
        return " or ".join(_type_name(a) for a in args if a is not type(None))
    if origin in (list, tuple):
        return f"a list of {_type_name(args[0])}" if args else "a list"
    if origin is dict:
        return "a table"
    return getattr(tp, "__name__", repr(tp))


def _dotted(where: str, key: Any) -> str:
    return f"{where}.{key}" if where else str(key)


def _label(where: str) -> str:
    return f"key {where!r}" if where else "the file"


def dump_toml(obj: Any) -> str:
    """TOML text of a config dataclass, readable back by :func:`load_toml` with ``type(obj)``.

    Nested dataclasses and mappings become tables; ``None`` values are left out (they are the
    schemas' "default" marker).

    Example
    -------
    >>> from overact_pin.pipeline import TuningConfig
    >>> print(dump_toml(TuningConfig()).splitlines()[:3])
    ['[robot]', 'builtin = "planar_3r"', 'fixed_base = false']
    """
    if not (dataclasses.is_dataclass(obj) and not isinstance(obj, type)):
        raise TypeError(f"dump_toml needs a dataclass instance, got {type(obj).__name__}")
    lines: list[str] = []
    _dump_table(obj, "", lines)
    return "\n".join(lines).strip() + "\n"


def _dump_table(obj: Any, where: str, lines: list[str]) -> None:
    items = (obj.items() if isinstance(obj, Mapping)
             else ((f.name, getattr(obj, f.name)) for f in dataclasses.fields(obj)))
    tables, values = [], []
    for key, value in items:
        if value is None:
            continue
        if (dataclasses.is_dataclass(value) and not isinstance(value, type)) or isinstance(
                value, Mapping):
            tables.append((key, value))
        else:
            values.append(f"{_toml_key(key)} = {_toml_value(value)}")
    if values:
        if where:
            lines.append(f"[{where}]")
        lines.extend(values)
        lines.append("")
    for key, value in tables:
        _dump_table(value, _dotted(where, _toml_key(key)), lines)


def _toml_key(key: Any) -> str:
    text = str(key)
    if text.replace("_", "").replace("-", "").isalnum() and text.isascii():
        return text
    return '"' + text.replace("\\", "\\\\").replace('"', '\\"') + '"'


def _toml_value(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else ("nan" if math.isnan(value)
                                                          else ("inf" if value > 0 else "-inf"))
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise TypeError(f"cannot write a {type(value).__name__} to TOML: {value!r}")


#: Names that moved to :mod:`overact_pin.pipeline.schema` (kept here as deprecated aliases).
_MOVED = ("GAConfig", "SearchConfig", "SuiteConfig", "TuningConfig", "load_tuning_config")


def __getattr__(name: str) -> Any:
    """Resolve the deprecated aliases of :data:`_MOVED` (with a ``DeprecationWarning``)."""
    if name in _MOVED:
        import importlib
        import warnings

        warnings.warn(f"overact_pin.config.{name} moved to overact_pin.pipeline.schema; import "
                      "it from there (or from overact_pin.pipeline)", DeprecationWarning,
                      stacklevel=2)
        return getattr(importlib.import_module("overact_pin.pipeline.schema"), name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


__all__ = ["dump_toml", "from_mapping", "load_toml"]
