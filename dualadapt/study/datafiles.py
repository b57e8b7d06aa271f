"""The study's data files, ``costs.csv`` and ``config.json``, written atomically.

Data only: :mod:`dualadapt.report` renders the tables (``table1.md``,
``results.md``, ...) from a result, and its callers hand the text to
``write_files``. Every file is written to a temporary name beside its
target and renamed, with the user's umask, so a reader never sees half a
file and an interrupted run leaves none.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # the result type, for the signatures only
    from .montecarlo import StudyResult

__all__ = [
    "atomic_write",
    "costs_csv",
    "costs_csv_pieces",
    "float_text",
    "write_files",
    "write_results",
]


def atomic_write(path: Path, data) -> None:
    """Write ``data`` to ``path`` atomically, with the user's umask.

    Parameters
    ----------
    path : Path
        The file; its directory must exist.
    data : bytes or iterable of str
        The content, or its pieces (encoded as UTF-8 one by one, so a large
        file is streamed).
    """
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        umask = os.umask(0)
        os.umask(umask)
        os.fchmod(fd, 0o666 & ~umask)  # mkstemp creates the file 0600
        with os.fdopen(fd, "wb") as fh:
            if isinstance(data, bytes):
                fh.write(data)
            else:  # streamed piece by piece
                for piece in data:
                    fh.write(piece.encode())
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def float_text(x: float) -> str:
    """A number as the data files write it: the ``repr`` of the float.

    Parameters
    ----------
    x : float

    Returns
    -------
    str
        The shortest text that reads back as the same float (``inf`` for
        a diverged trial).
    """
    return repr(float(x))


def costs_csv_pieces(result: StudyResult, chunk: int = 100):
    """``costs.csv`` piece by piece: the header, then ``chunk`` rows at a time.

    Parameters
    ----------
    result : StudyResult
    chunk : int
        Rows per piece (the file is the same for any value).

    Yields
    ------
    str
    """
    seed = result.config["seed"]
    yield "controller,trial,seed,cost,diverged\n"
    for name, cost in result.costs.items():
        diverged = result.diverged[name]
        for start in range(0, cost.size, chunk):
            part = slice(start, start + chunk)
            rows = zip(cost[part], diverged[part], strict=True)
            yield "".join(
                f"{name},{t},{seed},{float_text(c)},{int(d)}\n"
                for t, (c, d) in enumerate(rows, start=start)
            )


def costs_csv(result: StudyResult) -> str:
    """``controller,trial,seed,cost,diverged``, one row per trial.

    Parameters
    ----------
    result : StudyResult

    Returns
    -------
    str
    """
    return "".join(costs_csv_pieces(result))


def write_files(out, files: dict) -> dict:
    """Write text files atomically, with the user's umask.

    Parameters
    ----------
    out : path
        Directory (created if needed).
    files : dict of str to str
        File name -> content.

    Returns
    -------
    dict of str to Path
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    for name, text in files.items():
        atomic_write(out / name, text.encode())
        paths[name] = out / name
    return paths


def write_results(result: StudyResult, out) -> dict:
    """Write the study's data, ``costs.csv`` and ``config.json``, to ``out``.

    Parameters
    ----------
    result : StudyResult
    out : path
        Directory (created if needed).

    Returns
    -------
    dict of str to Path
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write(out / "costs.csv", costs_csv_pieces(result))  # streamed
    config = json.dumps(result.config, indent=2, sort_keys=True) + "\n"
    return {"costs.csv": out / "costs.csv", **write_files(out, {"config.json": config})}
