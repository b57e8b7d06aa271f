"""Checkpoints of a Monte Carlo run: one file per finished unit of work.

``DIR/chunks/`` holds ``NAME__INDEX.json`` for each finished unit (its
trials, costs and divergence flags), ``fingerprint`` (the SHA-256 of the
run's configuration) and ``config.json`` (the configuration itself, so that
a resumed run that does not match can name the setting that differs). Every
file is written atomically, so a run killed at any moment leaves only whole
units behind.
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np

from .datafiles import atomic_write

__all__ = ["Checkpoints", "ResumeMismatch", "fingerprint"]


class ResumeMismatch(ValueError):
    """``resume=True`` with results in ``out`` from another configuration."""


def fingerprint(config: dict) -> str:
    """The SHA-256 of ``config`` as JSON with sorted keys (hex digits).

    Parameters
    ----------
    config : dict
        The run's configuration (JSON-serialisable).

    Returns
    -------
    str
    """
    return hashlib.sha256(json.dumps(config, sort_keys=True).encode()).hexdigest()


def _differences(old: dict, new: dict, prefix="") -> list[str]:
    out = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f"{prefix}{key}.")
        elif a != b:
            out.append(f"{prefix}{key} ({a!r} there, {b!r} now)")
    return out


class Checkpoints:
    """The unit files of one run, in ``out/chunks/``.

    Opening them creates the folder, refuses a resumed run whose
    configuration differs from the one stored there, removes the units of an
    earlier run unless resuming, and stores this run's configuration.

    Parameters
    ----------
    out : path
        The run's output directory.
    config : dict
        The run's configuration (JSON-serialisable; what must match to
        resume).
    resume : bool
        Keep the units already in the folder.

    Raises
    ------
    ResumeMismatch
        If ``resume`` and the folder holds units of another configuration.
    """

    def __init__(self, out, config: dict, *, resume: bool):
        out = Path(out)
        self.resume = resume
        self.folder = out / "chunks"
        self.folder.mkdir(parents=True, exist_ok=True)
        plain = json.loads(json.dumps(config))  # as it reads back from disk
        stamp = fingerprint(config)
        stamp_path = self.folder / "fingerprint"
        config_path = self.folder / "config.json"
        if resume and stamp_path.exists() and stamp_path.read_text() != stamp:
            old = json.loads(config_path.read_text()) if config_path.exists() else {}
            differ = _differences(old, plain) or ["an unknown setting"]
            raise ResumeMismatch(
                f"The 'resume' parameter of run_table1 needs the results in {out} "
                f"to come from the same configuration; they differ in "
                f"{', '.join(differ)} (use another out directory, or drop --resume)."
            )
        if not resume:
            for old in self.folder.glob("*__*.json"):
                old.unlink()
        atomic_write(stamp_path, stamp.encode())
        atomic_write(config_path, json.dumps(plain, sort_keys=True).encode())

    def _path(self, name: str, index: int) -> Path:
        return self.folder / f"{name}__{index:05d}.json"

    def finished(self, units) -> dict:
        """The units already done (only when resuming).

        Parameters
        ----------
        units : iterable of (str, int, list of int)
            Controller name, unit index and trials of each unit.

        Returns
        -------
        dict
            ``(name, index) -> (cost, diverged)`` for each unit whose file
            exists, as ndarrays of float and bool.
        """
        done = {}
        if not self.resume:
            return done
        for name, index, _ in units:
            path = self._path(name, index)
            if path.exists():
                data = json.loads(path.read_text())
                done[name, index] = (
                    np.array(data["cost"], float),
                    np.array(data["diverged"], bool),
                )
        return done

    def save(self, name: str, index: int, trials, cost, diverged) -> None:
        """Store one finished unit.

        Parameters
        ----------
        name : str
            Controller name.
        index : int
            The unit's index among that controller's units.
        trials : list of int
            Its trial indices.
        cost : ndarray, shape (len(trials),)
        diverged : ndarray of bool, shape (len(trials),)
        """
        payload = {
            "trials": trials,
            "cost": [float(c) for c in cost],
            "diverged": diverged.tolist(),
        }
        atomic_write(self._path(name, index), json.dumps(payload).encode())
