"""Atomic writes and JSON + NPZ persistence of result dataclasses (private).

A result is saved as two files side by side: ``NAME.json`` (scalars, strings, nested plain data,
and the list of array fields) and ``NAME.npz`` (every numpy array). Both are written to a
temporary file in the same folder and moved into place with :func:`os.replace`, so a crash never
leaves a half-written result behind.
"""

from __future__ import annotations

import dataclasses
import io
import json
import os
import tempfile
import zipfile
import zlib
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from .exceptions import CheckpointError, OutputError, OveractError

T = TypeVar("T")

FORMAT_VERSION = 1


def ensure_dir(path: str | os.PathLike[str]) -> Path:
    """Create ``path`` (and parents) if needed and check it is a writable folder."""
    p = Path(path)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as e:
        raise OutputError(f"cannot create output folder {str(p)!r}: {e.strerror}", path=p) from e
    if not p.is_dir():
        raise OutputError(f"output path {str(p)!r} exists and is not a folder", path=p)
    if not os.access(p, os.W_OK):
        raise OutputError(f"output folder {str(p)!r} is not writable", path=p)
    return p


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically (temp file in the same folder + ``os.replace``)."""
    p = Path(path)
    ensure_dir(p.parent)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
        try:
            with os.fdopen(fd, "wb") as f:
                f.write(data)
                f.flush()
                os.fsync(f.fileno())
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp creates 0600; results are ordinary files
            os.replace(tmp, p)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
    except OSError as e:
        raise OutputError(f"cannot write {str(p)!r}: {e.strerror}", path=p) from e
    return p


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` (UTF-8) to ``path`` atomically."""
    return atomic_write_bytes(path, text.encode("utf-8"))


def atomic_write_json(path: str | os.PathLike[str], obj: Any) -> Path:
    """Write ``obj`` as indented JSON atomically; numpy scalars/arrays become plain lists."""
    return atomic_write_text(path, json.dumps(to_jsonable(obj), indent=2, sort_keys=False) + "\n")


def atomic_write_npz(path: str | os.PathLike[str], arrays: Mapping[str, np.ndarray]) -> Path:
    """Write a mapping of arrays as a compressed ``.npz`` atomically."""
    buf = io.BytesIO()
    payload: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}
    np.savez_compressed(buf, **payload)
    return atomic_write_bytes(path, buf.getvalue())


def to_jsonable(obj: Any) -> Any:
    """Convert numpy scalars/arrays, tuples, paths and dataclasses to JSON-compatible values."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: to_jsonable(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, Mapping):
        return {str(k): to_jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [to_jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return to_jsonable(obj.tolist())
    if isinstance(obj, np.generic):
        return obj.item()
    if isinstance(obj, float) and not np.isfinite(obj):
        return None if np.isnan(obj) else ("inf" if obj > 0 else "-inf")
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    return obj


def save_dataclass(obj: Any, path: str | os.PathLike[str], *, kind: str | None = None) -> Path:
    """Save a (frozen) dataclass of arrays and plain values as ``path.json`` + ``path.npz``.

    Array fields go to the NPZ; nested dataclasses are saved recursively (their arrays prefixed
    with ``field.``). ``path`` is given without suffix. Returns the JSON path.
    """
    base = Path(path)
    if base.suffix in (".json", ".npz"):
        base = base.with_suffix("")
    arrays: dict[str, np.ndarray] = {}
    meta = {"format": FORMAT_VERSION, "kind": kind or type(obj).__name__,
            "fields": _split(obj, "", arrays)}
    atomic_write_npz(base.with_suffix(".npz"), arrays)
    return atomic_write_json(base.with_suffix(".json"), meta)


def _split(obj: Any, prefix: str, arrays: dict[str, np.ndarray]) -> Any:
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {"__dataclass__": type(obj).__name__,
                **{f.name: _split(getattr(obj, f.name), f"{prefix}{f.name}.", arrays)
                   for f in dataclasses.fields(obj)}}
    if isinstance(obj, np.ndarray):
        key = prefix.rstrip(".")
        arrays[key] = obj
        return {"__array__": key}
    if isinstance(obj, (list, tuple)) and any(
        isinstance(v, np.ndarray) or dataclasses.is_dataclass(v) for v in obj
    ):
        return {"__list__": [_split(v, f"{prefix}{i}.", arrays) for i, v in enumerate(obj)]}
    return to_jsonable(obj)


def load_dataclass(
    path: str | os.PathLike[str],
    factories: Mapping[str, Callable[..., Any]],
    *,
    kind: str | None = None,
) -> Any:
    """Load what :func:`save_dataclass` wrote; ``factories`` maps dataclass names to classes.

    This is the one reader of saved results: whatever is wrong with the files (missing,
    truncated, not JSON, not an NPZ, an NPZ with pickled objects, another kind of result, or
    content the classes reject) is a :class:`CheckpointError` that names the file.

    Raises
    ------
    CheckpointError
        The files are missing, corrupted, foreign or of another kind.
    """
    base = Path(path)
    if base.suffix in (".json", ".npz"):
        base = base.with_suffix("")
    jpath, npath = base.with_suffix(".json"), base.with_suffix(".npz")
    meta = read_json(jpath, what="saved result")
    if meta.get("format") != FORMAT_VERSION or not isinstance(meta.get("fields"), dict):
        raise CheckpointError(f"saved result {str(jpath)!r} has an unknown format: not a result "
                              f"saved by overact_pin (expected format {FORMAT_VERSION} with a "
                              "'fields' table)", path=jpath)
    if kind is not None and meta.get("kind") != kind:
        raise CheckpointError(
            f"saved result {str(jpath)!r} is a {meta.get('kind')!r}, expected {kind!r}",
            path=jpath)
    top = meta["fields"].get("__dataclass__")
    try:
        known = isinstance(top, str) and factories[top] is not None
    except KeyError:
        known = False
    if not known:
        raise CheckpointError(f"saved result {str(jpath)!r} is corrupted: its fields are not a "
                              f"saved {kind or 'dataclass'} (found {top!r})", path=jpath)
    arrays = read_npz(npath, what="saved result")
    try:
        return _join(meta["fields"], arrays, factories)
    except OveractError as e:
        raise CheckpointError(f"saved result {str(base)!r} holds invalid content: {e}",
                              path=base) from e
    except (KeyError, TypeError, ValueError, AttributeError, IndexError) as e:
        raise CheckpointError(f"saved result {str(base)!r} is corrupted: "
                              f"{type(e).__name__}: {e}", path=base) from e


def read_json(path: str | os.PathLike[str], *, what: str = "file") -> dict[str, Any]:
    """Read a JSON object written by this package; :class:`CheckpointError` naming the file.

    ``what`` names the file in messages (``"saved result"``, ``"results file"``...).
    """
    p = Path(path)
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except FileNotFoundError as e:
        raise CheckpointError(f"{what} {str(p)!r} not found", path=p) from e
    except OSError as e:
        raise CheckpointError(f"cannot read {what} {str(p)!r}: {e.strerror}", path=p) from e
    except ValueError as e:  # JSON and UTF-8 decode errors
        raise CheckpointError(f"{what} {str(p)!r} is corrupted (not JSON: {e})", path=p) from e
    if not isinstance(data, dict):
        raise CheckpointError(f"{what} {str(p)!r} is corrupted (a JSON {type(data).__name__}, "
                              "expected an object)", path=p)
    return data


def read_npz(path: str | os.PathLike[str], *, what: str = "file") -> dict[str, np.ndarray]:
    """Read every array of an ``.npz`` (no pickles); :class:`CheckpointError` naming the file.

    A truncated or foreign file (not a zip archive, a damaged member, an object array) is
    reported as corrupted rather than as the zip or pickle error underneath.
    """
    p = Path(path)
    try:
        z = np.load(p, allow_pickle=False)
        if not isinstance(z, np.lib.npyio.NpzFile):
            raise ValueError("a single .npy array, not an .npz archive")
        with z:
            return {k: z[k] for k in z.files}
    except FileNotFoundError as e:
        raise CheckpointError(f"{what} {str(p)!r} not found", path=p) from e
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error) as e:
        raise CheckpointError(f"{what} {str(p)!r} is corrupted or truncated "
                              f"({type(e).__name__}: {e})", path=p) from e


def _join(node: Any, arrays: Mapping[str, np.ndarray], factories: Mapping[str, Any]) -> Any:
    if isinstance(node, dict):
        if "__array__" in node:
            return arrays[node["__array__"]]
        if "__list__" in node:
            return [_join(v, arrays, factories) for v in node["__list__"]]
        if "__dataclass__" in node:
            cls = factories[node["__dataclass__"]]  # KeyError: an unknown class
            kwargs = {k: _join(v, arrays, factories) for k, v in node.items()
                      if k != "__dataclass__"}
            return cls(**kwargs)
        return {k: _join(v, arrays, factories) for k, v in node.items()}
    return node
