"""What the viewers read of a record beyond its columns: its task space, and the error a sampled controller saw."""

from __future__ import annotations

import numpy as np

from cooppin.errors import InputError
from cooppin.model.task_space import TASK_SPACES, TaskSpace, task_space
from cooppin.record.record import Record


def record_task_space(record: Record) -> TaskSpace:
    """The task space of a record's run, by its summary's ``system.task``.

    A record made in code without that key gets the task space of its dimension n.

    Args:
        record: The run's record.

    Raises:
        InputError: If no task space has the record's dimension.
    """
    name = (record.summary.get("system") or {}).get("task")
    if name is not None:
        return task_space(name)
    for space in TASK_SPACES.values():
        if space.dim == record.n:
            return space
    raise InputError(f"no task space has n = {record.n} coordinates; the record names none (system.task)")


def measured_error(task: TaskSpace, xd: np.ndarray, xom: np.ndarray) -> np.ndarray:
    """The tracking error a sampled controller saw, x_od - x_om, T x n, from task vectors (T x n each).

    The task space's difference of the two poses, as ``e`` is of x_od and x_o.

    Args:
        task: The run's task space.
        xd: The desired poses x_od as task vectors, T x n.
        xom: The measured poses x_om as task vectors, T x n.
    """
    xd, xom = np.atleast_2d(np.asarray(xd, dtype=float)), np.atleast_2d(np.asarray(xom, dtype=float))
    if not len(xd):
        return np.zeros((0, task.dim))
    if task.batchable:
        return np.atleast_2d(task.difference(task.from_vector(xd), task.from_vector(xom)))
    return np.array([task.difference(task.from_vector(a), task.from_vector(b)) for a, b in zip(xd, xom)])


def record_measured_error(record: Record) -> np.ndarray:
    """x_od - x_om of a measured record, T x n (see :func:`measured_error`).

    Args:
        record: A measured run's record (it logs ``xom``).
    """
    return measured_error(record_task_space(record), record.task("xd"), record.task("xom"))
