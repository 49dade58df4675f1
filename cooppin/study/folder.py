"""The one reader and the one writer of a study folder's ``study.json``, and the folder's lock.

A study folder holds ``study.json`` (the spec and every point, written by
:func:`write_study`), ``results.parquet/`` (a folder of part files,
:mod:`cooppin.study.table`), the report and, with ``--keep-records``,
``runs/``. Every reader (a sweep resuming, ``sweep-report``,
:func:`~cooppin.study.table.study_table`) reads ``study.json`` through
:func:`read_study`, which refuses in one line what cooppin did not write:
text that is not JSON, a symbolic link, fields of the wrong type. Every
writer holds the folder's lock (:func:`study_lock`, a lock file beside the
folder, released when the process ends however it ends), so two sweeps into
one folder cannot mix, and :func:`write_study` refuses to replace the
``study.json`` of another study (other points) unless told to overwrite it.
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from cooppin.errors import InputError, OptionError, name_list
from cooppin.record.record import record_lock
from cooppin.version import __version__

if TYPE_CHECKING:  # folder.py is below the spec and the design, which write through it
    from cooppin.study.design import Point
    from cooppin.study.spec import StudySpec

#: The study description written beside the results.
STUDY_FILE = "study.json"
#: The largest ``study.json`` read [bytes] (a study of the largest allowed size is far below).
MAX_STUDY_BYTES = 1 << 30


@contextlib.contextmanager
def study_lock(folder: str | Path) -> Iterator[Path]:
    """Hold the lock of the study folder ``folder`` while writing it, or refuse at once (one line).

    Re-entrant within a thread: :func:`~cooppin.study.execute.run_study` holds it and
    writes the report under it.
    """
    out = Path(os.path.abspath(folder))
    with record_lock(out, busy=f"{out}: another cooppin sweep is writing this study folder now; wait for it to "
                               "finish, or choose another --out"):
        yield out


def _load(path: Path) -> object:
    if path.is_symlink():
        raise InputError(f"{path}: a symbolic link; a study folder holds its own {STUDY_FILE}")
    try:
        size = path.stat().st_size
        if size > MAX_STUDY_BYTES:
            raise InputError(f"{path}: {size} bytes, more than the {MAX_STUDY_BYTES} a {STUDY_FILE} may have")
        text = path.read_bytes().decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{path}: not UTF-8 text (byte {exc.start}): not written by cooppin sweep") from None
    except OSError as exc:
        raise InputError(f"cannot read {path}: {exc.strerror or exc}") from None
    try:
        return json.loads(text)
    except ValueError as exc:
        raise InputError(f"{path}: not the JSON cooppin sweep writes ({exc})") from None
    except RecursionError:
        raise InputError(f"{path}: not the JSON cooppin sweep writes (nested too deeply)") from None


def _field(path: Path, table: object, key: str, types: type | tuple[type, ...], where: str) -> Any:
    value = table.get(key) if isinstance(table, dict) else None
    if (isinstance(value, bool) and bool not in (types if isinstance(types, tuple) else (types,))) \
            or not isinstance(value, types):
        shown = repr(value)
        shown = shown if len(shown) <= 60 else shown[:57] + "..."
        raise InputError(f"{path}: {where}{key} is missing or of the wrong type ({shown}): not a study.json "
                         "written by cooppin sweep")
    return value


_NUMBER = (int, float, type(None))


def _check(path: Path, raw: object) -> dict[str, Any]:
    """``raw`` once every field a reader uses has its type."""
    if not isinstance(raw, dict):
        raise InputError(f"{path}: not a study (a JSON object), got {type(raw).__name__}")
    spec = _field(path, raw, "spec", dict, "")
    for key in ("name", "description", "design"):
        _field(path, spec, key, str, "spec.")
    _field(path, spec, "samples", (int, type(None)), "spec.")
    _field(path, spec, "seed", int, "spec.")
    controllers = _field(path, spec, "controllers", list, "spec.")
    if not all(isinstance(c, str) for c in controllers):
        raise InputError(f"{path}: spec.controllers must list names: not a study.json written by cooppin sweep")
    names = []
    for k, f in enumerate(_field(path, spec, "factors", list, "spec.")):
        where = f"spec.factors[{k}]."
        names.append(_field(path, f, "name", str, where))
        for key in ("numeric", "logarithmic"):
            _field(path, f, key, bool, where)
        _field(path, f, "values", (list, type(None)), where)
        for key in ("nominal_value", "low", "high", "mean", "std"):
            _field(path, f, key, _NUMBER, where)
        _field(path, f, "distribution", (str, type(None)), where)
    for k, p in enumerate(_field(path, raw, "points", list, "")):
        where = f"points[{k}]."
        for key in ("index", "sample"):
            _field(path, p, key, int, where)
        for key in ("point_id", "controller"):
            _field(path, p, key, str, where)
        values = _field(path, p, "values", dict, where)
        missing = [n for n in names if n not in values]
        if missing:
            raise InputError(f"{path}: {where}values lacks {name_list(missing)}: not a study.json written by "
                             "cooppin sweep")
    return raw


def read_study(folder: str | Path) -> dict[str, Any]:
    """The ``study.json`` of a study folder, once it is what :func:`write_study` writes.

    Raises:
        OptionError: No ``study.json`` (not a study folder).
        InputError: It is a symbolic link, not UTF-8, not JSON, or a field has the wrong type (one line).
    """
    path = Path(folder) / STUDY_FILE
    if not path.is_symlink() and not path.is_file():
        raise OptionError(f"{folder}: no {STUDY_FILE} here (not a study folder)")
    return _check(path, _load(path))


def point_ids(study: dict[str, Any]) -> list[str]:
    """The ids of a study's points, in its order."""
    return [p["point_id"] for p in study["points"]]


def write_study(folder: Path, spec: StudySpec, points: Sequence[Point], overwrite: bool = False) -> None:
    """Write ``folder/study.json`` for ``spec`` and its ``points``; the caller holds :func:`study_lock`.

    The same study (the same points, whatever the spec file's name or text) is
    written over freely: that is a resume. Another study's is replaced only with
    ``overwrite``; its rows stay in the table, and those of runs the new study
    shares (the same resolved run has the same id) count for it.

    Raises:
        OptionError: The folder holds another study and ``overwrite`` is False.
    """
    path = folder / STUDY_FILE
    if (path.is_symlink() or path.exists()) and not overwrite:
        old = point_ids(read_study(folder))
        new = [p.point_id for p in points]
        if old != new:
            shared = len(set(old) & set(new))
            raise OptionError(f"{folder}: holds another study ({len(old)} points, {shared} of them in this spec's "
                              f"{len(new)}); give --overwrite to replace its {STUDY_FILE}, or choose another --out")
    data = {"cooppin": __version__, "spec": spec.to_dict(), "spec_text": spec.text,
            "points": [p.to_dict() for p in points]}
    tmp = folder / f".{STUDY_FILE}.tmp"
    tmp.write_text(json.dumps(data, indent=1, default=str))
    os.replace(tmp, path)
