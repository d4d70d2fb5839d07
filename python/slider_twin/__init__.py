"""The LTU Slider digital twin from Python.

The same pipeline, logs, metrics and run directories as the ``slider-twin`` binary
(a rapier plant, the BLF/ASMC/PD controllers, QP allocation, PWM, motion capture), with
the controller written in Python if you like.

- :class:`Scenario`: ``Scenario.load(path)`` (or ``Scenario.builtin("hold_noload")``),
  ``scenario.edit({"dotted.key": value})`` as sweeps edit scenarios, ``scenario.get(key)``.
- :class:`Twin`: ``Twin(scenario, controller="blf" | "asmc" | "pd" | callable)``;
  ``step()``, ``run()``, ``results()``, ``metrics()``, ``write(dir)``.
- :func:`sweep`: a sweep file run on all cores, its table returned.
- :mod:`slider_twin.gym`: ``SliderEnv`` (``SliderTwin-v0``) and ``SliderVecEnv``.

A Python controller is called once per control tick as
``controller(e, ed, bounds, measured, t) -> tau`` where, all in the **world frame**:

- ``e`` (3,): pose error ``q - q_des`` ``[m, m, rad]`` (heading wrapped to (-pi, pi]);
- ``ed`` (3,): rate error ``dq - dq_des`` ``[m/s, m/s, rad/s]``;
- ``bounds`` (2, 3): row 0 the bound ``b`` on ``|e|``, row 1 the bound ``bd`` on ``|ed|``;
- ``measured`` (6,): the measured pose ``[x m, y m, theta rad]`` then velocity
  ``[vx m/s, vy m/s, omega rad/s]`` of the body origin;
- ``t``: time since the start (s);

and returns ``tau`` (3,), the world wrench ``[f_x N, f_y N, tau_z N m]`` (rotated to the
body frame and allocated to the thrusters by the pipeline).
"""

from __future__ import annotations

import csv
import io
import json
from typing import Any, Callable

import numpy as np

from . import _native
from ._native import OBS_LEN, Scenario, ScenarioError, VecEnv, columns

__all__ = [
    "OBS_LEN",
    "Scenario",
    "ScenarioError",
    "Twin",
    "VecEnv",
    "columns",
    "sweep",
]


def _frame(d: dict[str, np.ndarray], as_frame: bool | None):
    if as_frame is False:
        return d
    try:
        import pandas as pd
    except ImportError:
        if as_frame:
            raise
        return d
    return pd.DataFrame(d)


class Twin:
    """One run of a scenario.

    ``controller``: ``"blf"``, ``"asmc"``, ``"pd"`` (the scenario's tables), a callable
    (see the module docstring), ``"wrench"`` (``step(tau)`` commands the world wrench) or
    ``"duties"`` (``step(d)`` commands the eight thrust duties in [0, 1], allocation
    bypassed).

    A callable that raises, returns a wrong shape or a non-finite value makes ``step()``
    raise (the exception itself, or ``ValueError`` naming the shape or the value) and
    leaves the twin at the same tick: calling ``step()`` again retries it.
    """

    def __init__(self, scenario: Scenario | str, controller: str | Callable[..., Any] = "blf"):
        if not isinstance(scenario, Scenario):
            scenario = Scenario.load(str(scenario))
        self.scenario = scenario
        self._twin = _native.Twin(scenario, controller)

    def step(self, action=None) -> dict[str, Any] | None:
        """One control tick: its log row ``{column: value}``, or None once done."""
        return self._twin.step(action)

    def run(self) -> "Twin":
        """Runs every remaining tick; returns self."""
        self._twin.run()
        return self

    @property
    def done(self) -> bool:
        """Whether every tick is done."""
        return self._twin.done

    @property
    def ticks(self) -> int:
        """Ticks done so far."""
        return self._twin.ticks

    def state(self) -> dict[str, Any]:
        """The true plant state now (world frame, body origin)."""
        return self._twin.state()

    def release(self, name: str) -> bool:
        """Opens the docking latch on the free payload ``name`` (``[[free_payloads]]``)
        before the next tick, as the viewer's ``l`` key and a ``[[releases]]`` entry do;
        recorded in ``inputs.csv`` and ``events.csv``. True when it was held; False when
        it was free (nothing happens). An unknown name raises KeyError naming the
        scenario's free payloads."""
        return self._twin.release(name)

    def results(self, as_frame: bool | None = None):
        """The rows so far, ``{column: array}`` with the log's column names (a pandas
        DataFrame when pandas is installed, unless ``as_frame=False``). Numbers are
        float64 (an empty gain is NaN); ``payloads`` and ``barrier_clamped`` are str."""
        names, num, text = self._twin._columns()
        d: dict[str, np.ndarray] = {}
        for i, c in enumerate(names):
            d[c] = np.asarray(text[c], dtype=str) if c in text else num[:, i].copy()
        return _frame(d, as_frame)

    def metrics(self) -> dict[str, Any]:
        """The metrics of the rows so far, as ``metrics.json`` holds them."""
        return json.loads(self._twin._metrics_json())

    def write(self, directory) -> None:
        """Writes the run directory as the binary does (``scenario.toml``, ``log.csv``,
        ``metrics.json``)."""
        self._twin.write(str(directory))


def sweep(path, threads: int | None = None, out=None, as_frame: bool | None = None):
    """Runs the sweep file ``path`` (as ``slider-twin sweep``) on ``threads`` threads
    (all cores when None), writes its directory to ``out`` when given, and returns the
    sweep table (``sweep.csv``) as ``{column: array}`` (a DataFrame with pandas): numeric
    columns as float64 (empty cells NaN), the others as str."""
    text = _native._sweep_csv(str(path), threads, None if out is None else str(out))
    rows = list(csv.reader(io.StringIO(text)))
    header, body = rows[0], rows[1:]
    d: dict[str, np.ndarray] = {}
    for j, c in enumerate(header):
        col = [r[j] for r in body]
        d[c] = _column(col)
    return _frame(d, as_frame)


def _column(col: list[str]) -> np.ndarray:
    """A sweep table column: integers (case, seed, counts) as int64 or uint64 (a seed
    is a u64), other numbers as float64 (empty cells NaN), anything else as str."""
    try:
        ints = [int(x) for x in col]
        if all(-(2**63) <= i < 2**63 for i in ints):
            return np.array(ints, dtype=np.int64)
        if all(0 <= i < 2**64 for i in ints):
            return np.array(ints, dtype=np.uint64)
    except ValueError:
        pass
    try:
        return np.array([float(x) if x != "" else np.nan for x in col], dtype=np.float64)
    except ValueError:
        return np.asarray(col, dtype=str)
