"""cellad: the adhesion of an inflated cell through mobile receptors (cellad-cont), from Python.

The numerics are the Rust crate's own, called through its native module: a result here is
bit-identical to the command line's on the same inputs.

    >>> import cellad
    >>> s = cellad.solve(rho_l=0.5)              # the groups of MODEL.md, by name
    >>> s.F_ad, s.height, s.valid
    >>> s.profile()                              # a pandas DataFrame along phi
    >>> r = cellad.sweep("sweeps/ligand.json")   # or the scene as a dict
    >>> r.branches["rho_l"].points[["rho_l", "F_ad"]]
    >>> r.branches["rho_l"].events[0]["value"]   # the saturation kink

Errors are exceptions with the command line's messages: `SceneError` (a `ValueError`)
for bad input, naming the key; `SolveError` for a solve or run that failed.
"""

from __future__ import annotations

import json
import math
import os
import sys
import threading
import time
from typing import Any, Dict, List, Mapping, Optional, Union

import numpy as np

from . import _cellad
from ._cellad import SceneError, SolveError

__all__ = [
    "solve",
    "sweep",
    "groups",
    "Solution",
    "SweepResult",
    "Branch",
    "Map",
    "SceneError",
    "SolveError",
    "__version__",
]

__version__: str = _cellad.__version__

try:  # pandas is optional: without it tables are dicts of NumPy arrays.
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised where pandas is absent
    _pd = None

# The profile CSV's names of the fields whose JSON names differ.
_CSV_NAMES = {
    "j": "J",
    "j_sp": "J_sp",
    "j_e": "J_e",
    "curvature": "C",
    "curvature_rate": "G",
}

# How often a waiting call looks for Ctrl-C, in seconds.
_POLL = 0.05


def _table(rows: List[Dict[str, Any]]):
    """Rows as a DataFrame (a dict of NumPy arrays without pandas), columns in order."""
    columns: Dict[str, list] = {}
    for row in rows:
        for key, value in row.items():
            columns.setdefault(key, []).append(value)
    if _pd is not None:
        return _pd.DataFrame(columns)
    return {k: np.asarray(v) for k, v in columns.items()}


def _in_thread(call, *args, on_wait=None, on_interrupt=None):
    """Run a native call (which releases the GIL) in a worker thread, waiting in short
    sleeps so that Ctrl-C raises KeyboardInterrupt within about 50 ms; `on_interrupt`
    is called first (a sweep is told to stop: no job begins after it, and it writes
    nothing). A job or solve already running finishes in the background, its result
    dropped."""
    outcome: Dict[str, Any] = {}

    def work():
        try:
            outcome["value"] = call(*args)
        except BaseException as e:  # handed to the caller's thread
            outcome["error"] = e

    worker = threading.Thread(target=work, daemon=True)
    worker.start()
    try:
        while worker.is_alive():
            worker.join(_POLL)
            if on_wait is not None:
                on_wait()
    except KeyboardInterrupt:
        if on_interrupt is not None:
            on_interrupt()
        raise
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


class Solution:
    """One solution, as `cellad-cont solve --json` gives it.

    Every observable and identity is an attribute by its name (`F_ad`, `F_ad_km`, `p_f`,
    `p_c`, `p_m`, `height`, `u_c`, `phi_c`, `phi_s`, `rho_B`, `rho_T`, `lambda_B`,
    `lambda_T`, `residual`, `force_balance_error`, `volume_error`, `receptor_error`,
    `tension_spread`; with bending also `edge_reaction`, `edge_curvature_rate`,
    `top_curvature`, `bending_energy`, `boundary_layer`). Also: `valid`, `violations`,
    `params` (the groups), `si` (the SI values, in an SI solve), `route` (how it was
    reached), `fluid` (with bending: the fluid model's solution at the same groups) and
    `record` (the whole JSON object).
    """

    def __init__(self, record: Dict[str, Any], profile_rows: List[Dict[str, Any]]):
        self.record = record
        self._profile_rows = profile_rows

    def __getattr__(self, name: str):
        record = self.__dict__.get("record", {})
        if name in record:
            return record[name]
        raise AttributeError(f"Solution has no {name!r}; it has {', '.join(record)}")

    @property
    def valid(self) -> bool:
        """Whether every validity condition of MODEL.md §7 holds (and the accuracy)."""
        return bool(self.record["valid"])

    @property
    def violations(self) -> List[str]:
        """The names of the violated conditions."""
        return list(self.record["violations"])

    @property
    def params(self) -> Dict[str, float]:
        """The groups (κ̄_b where nonzero)."""
        return dict(self.record["params"])

    @property
    def si(self) -> Optional[Dict[str, float]]:
        """The observables in SI units, in an SI solve (else None)."""
        return self.record.get("si")

    def profile(self):
        """The profile along φ: a pandas DataFrame (a dict of NumPy arrays without
        pandas), one row per integration node, with the columns of the command line's
        profile CSV (phi, u, h, lambda, mu, tau, rho, f_b, J, J_sp, J_e; with bending also
        tension, C, c_s, c_phi, G, carried_force and carried_load, over the free membrane).
        """
        rows = [{_CSV_NAMES.get(k, k): v for k, v in row.items()} for row in self._profile_rows]
        return _table(rows)

    def __repr__(self) -> str:
        return (
            f"Solution(F_ad={self.record['F_ad']!r}, height={self.record['height']!r}, "
            f"valid={self.valid})"
        )


def _record_of(start) -> Dict[str, Any]:
    """A start's record as the native solve reads it: a branch's point or mark (dicts of
    a sweep's summary), or a Solution (whose SI inputs sit at the top of its record)."""
    if isinstance(start, Solution):
        record = dict(start.record)
        if "inputs" in record:
            record["si"] = {"inputs": record["inputs"]}
        return record
    if isinstance(start, Mapping):
        return dict(start)
    raise TypeError(f"start: a Solution or a point of a branch (a dict), not {type(start).__name__}")


def solve(
    *,
    si: Optional[Mapping[str, float]] = None,
    method: str = "adaptive",
    tol: Optional[float] = None,
    steps: Optional[int] = None,
    start: Optional[Union["Solution", Mapping[str, Any]]] = None,
    **groups: float,
) -> Solution:
    """Solve the cell at one parameter set.

    Groups by keyword (`r0`, `zeta`, `kappa`, `gamma`, `gamma3`, `h0`, `rho_l`,
    `kappa_b`), the rest at the thesis' original state; or `si={...}` with SI inputs
    (`rho_l` in m⁻², `bending_modulus` in J, … as `cellad-cont groups` lists them), not
    both. `method` is "adaptive" (with `tol`, default 1e-10) or "rk4" (with `steps`).
    Where Newton from the free sphere does not converge, the point is reached by
    continuation, as `cellad-cont solve` does.

    `start` restarts from a point of a result, as `cellad-cont solve --from`: a Solution,
    or a branch's point or mark (`result.branches["rho_l"].point(5)`). Its groups (or,
    in SI, its inputs) are the base the keywords change, and Newton starts from it.

    Raises SceneError for bad input and SolveError where no solution is found. An
    invalid solution is returned, with `valid` False and its `violations`.
    """
    pairs = [(k, float(v)) for k, v in groups.items()]
    si_pairs = None if si is None else [(k, float(v)) for k, v in si.items()]
    start_text = None if start is None else json.dumps(_record_of(start))
    text, rows = _in_thread(_cellad.solve, pairs, si_pairs, method, tol, steps, start_text)
    record = json.loads(text)
    return Solution(record, json.loads(rows))


class Branch:
    """One computed branch of a sweep.

    `points`: a DataFrame, one row per point (the groups, then every observable and
    identity, `valid`); `events`: the kinks, folds, validity boundaries (each a dict with
    its `kind`, `value`, `bracket` and fields); `marks`: the solutions at the marks
    (dicts); `stop`: how the branch ended, as its sentence ("reached" where it reached its
    end); `param`, `log`, `name`; `record`: the branch's summary.json object.
    """

    def __init__(self, record: Dict[str, Any]):
        self.record = record
        self.name: str = record["name"]
        self.param: str = record["param"]
        self.log: bool = record["log"]
        self.events: List[Dict[str, Any]] = record["events"]
        self.marks: List[Dict[str, Any]] = record["marks"]
        self.stop: str = record["stop"]

    @property
    def reached(self) -> bool:
        """Whether the branch reached its end."""
        return self.stop == "reached"

    @property
    def points(self):
        """The points as a table: the groups, the observables and identities, validity."""
        rows = []
        for p in self.record["points"]:
            row = dict(p["params"])
            for key, value in p.items():
                if key in ("params", "violations", "si"):
                    continue
                row[key] = value
            if p.get("si"):
                for key, value in p["si"].items():
                    if key != "inputs":
                        row[f"{key} [SI]"] = value
            rows.append(row)
        return _table(rows)

    def point(self, k: int) -> Dict[str, Any]:
        """Point `k` as its record (a start for `cellad.solve(start=...)`)."""
        return self.record["points"][k]

    def kinks(self) -> List[Dict[str, Any]]:
        """The saturation kinks found on the branch."""
        return [e for e in self.events if e["kind"] == "kink"]

    def __repr__(self) -> str:
        return f"Branch({self.name!r}, {len(self.record['points'])} points, {self.stop!r})"


class Map:
    """A parameter map: `values` (a 2-D NumPy array, rows along `y`, columns along `x`,
    NaN where a row did not reach), `x`, `y` (NumPy arrays of the axes' values),
    `x_param`, `y_param`, `quantity`, `of` ("solution" or "kink") and `record`."""

    def __init__(self, record: Dict[str, Any]):
        self.record = record
        self.name: str = record["name"]
        self.quantity: str = record["quantity"]
        self.of: str = record["of"]
        self.x = np.asarray(record["x"]["values"], dtype=float)
        self.y = np.asarray(record["y"]["values"], dtype=float)
        self.x_param: str = record["x"]["param"]
        self.y_param: str = record["y"]["param"]
        self.values = np.array(
            [[math.nan if v is None else v for v in row] for row in record["values"]],
            dtype=float,
        )

    def __repr__(self) -> str:
        return f"Map({self.name!r}, {self.values.shape[0]} x {self.values.shape[1]})"


class SweepResult:
    """What a sweep gives: `branches` and `maps` by name, `scene` (its name),
    `summary` (summary.json as a dict) and `out` (the directory written, or None)."""

    def __init__(self, summary: Dict[str, Any], out: Optional[str]):
        self.summary = summary
        self.scene: str = summary["scene"]
        self.out = out
        self.branches: Dict[str, Branch] = {
            b["name"]: Branch(b) for b in summary["branches"]
        }
        self.maps: Dict[str, Map] = {m["name"]: Map(m) for m in summary.get("maps", [])}

    def __repr__(self) -> str:
        return (
            f"SweepResult({self.scene!r}, branches={list(self.branches)}, "
            f"maps={list(self.maps)})"
        )


class _ProgressLine:
    """One line on stderr, rewritten at most twice a second: points found and jobs
    finished (a notebook shows stderr beneath the cell)."""

    def __init__(self, scene: str, counter):
        self.scene, self.counter, self.last = scene, counter, 0.0

    def __call__(self, final: bool = False):
        now = time.monotonic()
        if not final and now - self.last < 0.5:
            return
        self.last = now
        c = self.counter
        end = "\n" if final else ""
        sys.stderr.write(f"\r{self.scene}: {c.points} points, {c.finished} of {c.jobs} jobs{end}")
        sys.stderr.flush()


def sweep(
    scene: Union[str, os.PathLike, Mapping[str, Any]],
    out: Optional[Union[str, os.PathLike]] = None,
    progress: bool = False,
) -> SweepResult:
    """Run a scene: a path to a scene file, or the scene as Python data (the JSON of a
    scene file, as dicts and lists).

    `out=None` writes nothing; a directory receives the command line's files (data,
    charts, summary.json last), each written whole through a temporary file. Raises
    SceneError (naming the file and the key) for a bad scene; a branch that stops short
    is not an error: its `stop` says why. `progress=True` shows the points found and the
    jobs finished on one line of stderr while it runs.
    """
    if isinstance(scene, Mapping):
        text, file = json.dumps(scene), "<scene>"
    else:
        file = os.fspath(scene)
        try:
            with open(file, encoding="utf-8") as f:
                text = f.read()
        except OSError as e:
            raise SceneError(f"{file}: {e.strerror or e}") from None
    target = None if out is None else os.fspath(out)
    counter = _cellad.prepare(text, file)
    line = _ProgressLine(json.loads(text).get("name", file), counter) if progress else None
    summary = _in_thread(
        _cellad.sweep, text, file, target, counter, on_wait=line, on_interrupt=counter.stop
    )
    if line is not None:
        line(final=True)
    return SweepResult(json.loads(summary), target)


def groups(si: Optional[Mapping[str, float]] = None) -> Dict[str, Any]:
    """The SI inputs (the physical state of MODEL.md §10, changed by `si`), the groups
    they give, and the scales back to SI: `{"inputs": ..., "groups": ..., "scales": ...}`
    as `cellad-cont groups --json` prints it."""
    pairs = [] if si is None else [(k, float(v)) for k, v in si.items()]
    return json.loads(_cellad.groups(pairs))
