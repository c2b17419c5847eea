"""Provenance of every result file: package versions, git revision, machine; atomic writes."""

from __future__ import annotations

import json
import math
import os
import platform
import subprocess
import tempfile
from importlib import metadata
from pathlib import Path

import numpy as np

from .errors import InputError, NumericalError, quote, quote_path

_PACKAGES = ("isph-verify", "numpy", "scipy", "scikit-fem", "pyamg", "matplotlib", "jinja2")


def versions() -> dict:
    """Installed versions of Python and the numerical stack."""
    out = {"python": platform.python_version()}
    for name in _PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def git_revision() -> str | None:
    """The git revision of the checkout this package is imported from (None if not a checkout)."""
    here = Path(__file__).resolve().parent
    try:
        rev = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
    except (OSError, subprocess.SubprocessError):
        return None
    if rev.returncode != 0:
        return None
    dirty = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=no"],
        cwd=here,
        capture_output=True,
        text=True,
        timeout=5,
        check=False,
    ).stdout.strip()
    return rev.stdout.strip() + ("-dirty" if dirty else "")


def machine() -> dict:
    return {
        "platform": platform.platform(),
        "processor": platform.machine(),
        "cpus": os.cpu_count(),
    }


def provenance() -> dict:
    return {"versions": versions(), "git_revision": git_revision(), "machine": machine()}


def _key_text(path: tuple) -> str:
    """``("rows", 3, "rms_u")`` -> ``rows[3].rms_u``."""
    out = ""
    for k in path:
        out += f"[{k}]" if isinstance(k, int) else (f".{k}" if out else str(k))
    return out or "(top level)"


def _non_finite(x, path: tuple):
    raise NumericalError(
        f"result: non-finite value {x!r} at {_key_text(path)[:80]}; "
        "a result with NaN or inf is never written"
    )


def _jsonable(obj, path: tuple = ()):
    """``obj`` as plain JSON types; NumericalError naming the key path of the first
    non-finite number (JSON has none, and a result holding one is not evidence)."""
    if isinstance(obj, dict):
        return {str(k): _jsonable(v, path + (str(k),)) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [_jsonable(v, path + (i,)) for i, v in enumerate(obj)]
    if isinstance(obj, np.ndarray):
        if obj.dtype.kind in "fc" and not np.isfinite(obj).all():
            idx = tuple(int(i) for i in np.argwhere(~np.isfinite(obj))[0])
            _non_finite(obj[idx].item(), path + idx)
        return _jsonable(obj.tolist(), path)
    if isinstance(obj, np.generic):
        return _jsonable(obj.item(), path)
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, float) and not math.isfinite(obj):
        _non_finite(obj, path)
    return obj


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _oserror(exc: OSError) -> str:
    return exc.strerror or exc.__class__.__name__


def validate_output(path, suffix: str | None = None, what: str = "--out") -> Path:
    """Check an output file name before any work; return it as a Path.

    Refused with a one-line InputError: an empty name, a wrong suffix, an existing folder or
    non-regular file, a folder that does not exist, or one in which a file cannot be created.
    Writability is tested by creating and removing a temporary file (``os.access`` answers
    yes for root and under /proc, where creating a file fails).

    Parameters
    ----------
    path : str or Path
        The output file name.
    suffix : str, optional
        Required suffix, e.g. ``".json"``.
    what : str
        The parameter named in messages.

    Returns
    -------
    Path
        ``path``.
    """
    if path is None or not str(path).strip():
        raise InputError(f"{what}: expected a file name, got {quote(path)}")
    text = str(path)
    p = Path(text)
    try:
        if text.endswith(("/", os.sep)) or p.is_dir() or not p.name:
            raise InputError(f"{what}: {quote_path(text)} is a folder; expected a file name")
        if suffix is not None and p.suffix != suffix:
            raise InputError(
                f"{what}: expected a file name ending in {suffix}, got {quote_path(text)}"
            )
        if p.exists() and not p.is_file():
            raise InputError(f"{what}: {quote_path(text)} exists and is not a regular file")
        folder = p.parent
        if not folder.is_dir():
            raise InputError(f"{what}: folder {quote_path(folder)} does not exist")
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".isph-probe-", suffix=".tmp")
        os.close(fd)
        os.unlink(probe)
    except OSError as exc:
        raise InputError(
            f"{what}: cannot write in the folder of {quote_path(text)} ({_oserror(exc)})"
        ) from None
    except ValueError as exc:  # e.g. an embedded NUL character
        raise InputError(f"{what}: invalid file name {quote_path(text)} ({exc})") from None
    return p


def write_outputs(outputs, what: str = "--out") -> None:
    """Write several files as one: every name validated first, every file written to a
    temporary in its folder, and only when all are complete renamed in the given order
    (callers put the JSON, which names the others, last). On any failure no final file is
    created or changed: already renamed ones are restored from a hard-linked backup.

    Parameters
    ----------
    outputs : sequence of (path, write)
        ``write(fh)`` writes the file's bytes to a binary file object.
    what : str
        The parameter named in messages.
    """
    paths = [validate_output(p, what=what) for p, _ in outputs]
    if len({os.path.abspath(p) for p in paths}) != len(paths):
        raise InputError(
            f"{what}: two outputs have the same name "
            f"({', '.join(quote(str(p), 40) for p in paths)})"
        )
    temps, backups, done, current = [], {}, [], paths[0] if paths else None
    try:
        for p, (_, write) in zip(paths, outputs):
            current = p
            fd, tmp = tempfile.mkstemp(dir=p.parent, prefix=f".{p.name}.", suffix=".tmp")
            temps.append(tmp)
            with os.fdopen(fd, "wb") as fh:
                write(fh)
            os.chmod(tmp, 0o666 & ~_umask())  # mkstemp makes 0600; results are ordinary files
        for p, tmp in zip(paths, temps):
            current = p
            if p.exists():
                bak = f"{tmp}.bak"
                try:
                    os.link(p, bak)
                    backups[p] = bak
                except OSError:
                    pass  # no hard links here: a failure would leave the new file
            os.replace(tmp, p)
            done.append(p)
    except BaseException as exc:
        for p in reversed(done):  # undo the renames already made
            try:
                if p in backups:
                    os.replace(backups.pop(p), p)
                else:
                    p.unlink(missing_ok=True)
            except OSError:
                pass
        for tmp in temps:
            Path(tmp).unlink(missing_ok=True)
        if isinstance(exc, OSError):
            raise InputError(
                f"{what}: cannot write {quote_path(current)} ({_oserror(exc)}); nothing written"
            ) from None
        raise
    finally:
        for bak in backups.values():
            Path(bak).unlink(missing_ok=True)


def _json_bytes(record: dict) -> bytes:
    return json.dumps(_jsonable(record), indent=1, allow_nan=False).encode()


def _atomic_write(path: Path, write) -> None:
    write_outputs([(path, write)])


def write_json(path, record: dict) -> None:
    """Write ``record`` as JSON atomically (temp file, then rename).

    NumericalError (nothing written) if the record holds a non-finite number."""
    text = _json_bytes(record)
    write_outputs([(path, lambda fh: fh.write(text))])


def write_npz(path, **arrays) -> None:
    """Write arrays to NPZ atomically (deflated at level 1, see ``_savez``)."""
    write_outputs([(path, lambda fh: _savez(fh, arrays))])


def _savez(fh, arrays) -> None:
    """``np.savez_compressed`` at zlib level 1 instead of 6: measured on a 400 x 400 run,
    half the time (0.35 s instead of 0.64 s) for a file 5 % larger (3.71 MB, 3.55 MB;
    stored: 11.8 MB). Read back by ``np.load`` like any NPZ. ``arrays``: a dict or an
    iterable of (name, array) pairs, written in that order."""
    import zipfile

    members = arrays.items() if isinstance(arrays, dict) else arrays
    with zipfile.ZipFile(fh, "w", compression=zipfile.ZIP_DEFLATED, compresslevel=1) as z:
        for name, value in members:
            with z.open(name + ".npy", "w", force_zip64=True) as f:
                np.lib.format.write_array(f, np.asanyarray(value), allow_pickle=False)


def npz_bytes(arrays: dict) -> bytes:
    """The NPZ file of ``arrays`` (as ``write_npz`` writes it) in memory, e.g. to compress it
    in a worker thread (zlib releases the GIL) while the caller does other work, then hand
    it to ``write_json_npz(..., compressed=)``."""
    import io

    buf = io.BytesIO()
    _savez(buf, arrays)
    return buf.getvalue()


def npz_bytes_streamed(first: dict, rest) -> bytes:
    """``npz_bytes({**first, **rest.result()})``, with ``first``'s members compressed while
    ``rest`` (a ``concurrent.futures.Future`` of the remaining arrays) is still being computed:
    ``run`` compresses the particle positions, kinds and lattice indices in a worker thread
    during the solve (zlib releases the GIL) and hands it the fields when they exist. The
    members are in the same order, so the file reads back the same (tested). An exception
    set on ``rest`` is raised here, so the worker never waits for fields that will not
    come."""
    import io

    def members():
        yield from first.items()
        yield from rest.result().items()

    buf = io.BytesIO()
    _savez(buf, members())
    return buf.getvalue()


def write_json_npz(
    json_path, record: dict, arrays: dict, what: str = "--out", compressed: bytes | None = None
) -> tuple:
    """Write a result pair: ``json_path`` and the NPZ beside it (same stem), as one.

    Both names are validated before anything is written; the NPZ is renamed into place
    first and the JSON last, only when both are complete (see ``write_outputs``).

    Parameters
    ----------
    json_path : str or Path
        The JSON result file (must end in ``.json``).
    record : dict
        The JSON record (NumericalError if it holds a non-finite number).
    arrays : dict
        The NPZ arrays.
    what : str
        The parameter named in messages.
    compressed : bytes, optional
        ``npz_bytes(arrays)`` if already formed: written as the NPZ instead of compressing
        ``arrays`` again.

    Returns
    -------
    (Path, Path)
        The JSON and NPZ paths.
    """
    out = validate_output(json_path, ".json", what)
    npz = validate_output(out.with_suffix(".npz"), ".npz", what)
    text = _json_bytes(record)

    def write_npz_file(fh):
        if compressed is None:
            _savez(fh, arrays)
        else:
            fh.write(compressed)

    write_outputs([(npz, write_npz_file), (out, lambda fh: fh.write(text))], what)
    return out, npz


def write_text(path, text: str) -> None:
    """Write ``text`` (UTF-8) atomically."""
    data = text.encode()
    write_outputs([(path, lambda fh: fh.write(data))])


def _refuse_constant(token: str):
    raise ValueError(f"non-finite number {token}")


def read_json(path, what: str = "result file") -> dict:
    """Read a JSON result file, turning every failure into a one-line InputError.

    Non-finite tokens (``NaN``, ``Infinity``, ``-Infinity``), which Python's parser accepts
    but JSON does not have, are refused: no result file the package writes holds one."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise InputError(f"{what}: {quote_path(path)} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(
            f"{what}: cannot read {quote_path(path)} ({exc.__class__.__name__})"
        ) from None
    try:
        return json.loads(text, parse_constant=_refuse_constant)
    except json.JSONDecodeError as exc:
        raise InputError(
            f"{what}: {quote_path(path)} is not valid JSON (line {exc.lineno}, column {exc.colno})"
        ) from None
    except ValueError as exc:  # non-finite constant
        raise InputError(
            f"{what}: {quote_path(path)} holds a {exc}; a result file never does"
        ) from None
    except RecursionError:
        raise InputError(f"{what}: {quote_path(path)} is nested too deeply") from None


def read_toml(path, what: str) -> dict:
    """Read a TOML input file (scene, study), every failure a one-line InputError naming
    ``what``: missing, unreadable, not TOML, nested absurdly deep or with absurd numbers."""
    import tomllib

    path = Path(path)
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise InputError(f"{what}: {str(path)[:80]!r} does not exist") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(
            f"{what}: cannot read {str(path)[:80]!r} ({exc.__class__.__name__})"
        ) from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{what}: not valid TOML: {str(path)[:80]!r} ({str(exc)[:80]})") from None
    except (RecursionError, ValueError) as exc:  # absurd nesting, huge numbers
        raise InputError(
            f"{what}: {str(path)[:80]!r} cannot be parsed ({exc.__class__.__name__})"
        ) from None
