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
import numbers
import os
import sys
import threading
import time
import warnings
from typing import Any, Dict, List, Mapping, Optional, Union

import numpy as np

from . import _cellad
from ._cellad import SceneError, SolveError

__all__ = [
    "solve",
    "sweep",
    "groups",
    "units",
    "Solution",
    "SweepResult",
    "Branch",
    "Map",
    "Stop",
    "SceneError",
    "SolveError",
    "__version__",
]

__version__: str = _cellad.__version__

try:  # pandas is optional: without it tables are dicts of NumPy arrays.
    import pandas as _pd
except ImportError:  # pragma: no cover - exercised where pandas is absent
    _pd = None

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


def _in_thread(call, *args, on_wait=None, on_interrupt=None, abandoned=""):
    """Run a native call (which releases the GIL) in a worker thread, waiting in short
    sleeps so that Ctrl-C raises KeyboardInterrupt within about 50 ms.

    With `on_interrupt` (a sweep: it tells the run to stop) the call is then waited for:
    its running jobs end before their next step (within about a second; a bending
    branch still finding its start, later), and with an output directory the finished
    ones are on disk, resumable. A second Ctrl-C stops the waiting, and the
    KeyboardInterrupt says `abandoned`: what goes on in the background. A solve is not
    waited for: it finishes in the background, its result dropped.
    """
    outcome: Dict[str, Any] = {}
    # Waited on, not the thread: a Thread.join interrupted by Ctrl-C can leave is_alive()
    # False while the thread runs (CPython gh-90882).
    done = threading.Event()

    def work():
        try:
            outcome["value"] = call(*args)
        except BaseException as e:  # handed to the caller's thread
            outcome["error"] = e
        finally:
            done.set()

    threading.Thread(target=work, daemon=True).start()
    try:
        while not done.wait(_POLL):
            if on_wait is not None:
                on_wait()
    except KeyboardInterrupt:
        if on_interrupt is None:
            raise
        on_interrupt()
        asked = time.monotonic()
        told = False
        try:
            while not done.wait(_POLL):
                if not told and time.monotonic() - asked > 1.0:
                    told = True
                    sys.stderr.write(
                        "cellad: stopping: waiting for the running jobs to reach their next "
                        "step (Ctrl-C again to stop waiting)\n"
                    )
        except KeyboardInterrupt:
            raise KeyboardInterrupt(abandoned) from None
        said = outcome.get("error")
        if isinstance(said, SolveError):
            # What the stopped run left, and how to go on.
            raise KeyboardInterrupt(str(said)) from None
        raise
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def _number(key: str, value: Any) -> float:
    """`value` as a float: a Python or NumPy number, not a string or a bool."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{key} = {value!r}: a number is needed, not {type(value).__name__}")
    try:
        number = float(value)
    except OverflowError:
        number = math.inf
    if math.isinf(number) and not (isinstance(value, (float, np.floating)) and np.isinf(value)):
        raise SceneError(f"{key}: a number beyond the range of a double (about 1.8e308)")
    return number


def _pairs(where: str, values: Mapping[str, Any]) -> List[tuple]:
    """A mapping of names to numbers as (name, float) pairs."""
    if not isinstance(values, Mapping):
        raise TypeError(f"{where}: a dict of names to numbers, not {type(values).__name__}")
    prefix = f"{where}." if where else ""
    return [(str(k), _number(f"{prefix}{k}", v)) for k, v in values.items()]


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

    def __init__(self, record: Dict[str, Any], profile_csv: Optional[str]):
        self.record = record
        self._profile_csv = profile_csv

    def __getattr__(self, name: str):
        record = self.__dict__.get("record", {})
        if name in record:
            return record[name]
        raise AttributeError(f"Solution has no {name!r}; it has {', '.join(record)}")

    def __dir__(self):
        return sorted(set(super().__dir__()) | set(self.record))

    @property
    def fluid(self) -> Optional["Solution"]:
        """With bending: the fluid model's solution at the same groups (its observables and
        identities; its profile is `cellad.solve` at kappa_b=0). Else None."""
        fluid = self.record.get("fluid")
        return None if fluid is None else Solution(fluid, None)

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
        profile CSV (phi, u, h, lambda, mu, tau, rho, f_b, J, J_sp, J_e; in SI also
        u [m], h [m], rho [m⁻²], f_b [N/m²]; with bending also tension, C, c_s, c_phi, G,
        carried_force and carried_load, over the free membrane), value for value.
        """
        if self._profile_csv is None:
            raise ValueError("this solution carries no profile: solve at its groups for one")
        lines = self._profile_csv.splitlines()
        names = lines[0].split(",")
        values = np.array([[float(v) for v in line.split(",")] for line in lines[1:]], dtype=float)
        values = values.reshape(len(lines) - 1, len(names))
        columns = {name: values[:, k] for k, name in enumerate(names)}
        if _pd is not None:
            return _pd.DataFrame(columns)
        return columns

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

    Raises SceneError for bad input (TypeError for a value that is not a number) and
    SolveError where no solution is found. An invalid solution is returned, with `valid`
    False and its `violations`.
    """
    pairs = _pairs("", groups)
    si_pairs = None if si is None else _pairs("si", si)
    if not isinstance(method, str):
        raise TypeError(f"method = {method!r}: \"adaptive\" or \"rk4\"")
    if tol is not None:
        tol = _number("tol", tol)
    if steps is not None:
        if isinstance(steps, bool) or not isinstance(steps, numbers.Integral):
            raise TypeError(f"steps = {steps!r}: a whole number of steps is needed")
        if not 1 <= steps < 2**63:
            raise SceneError(f"steps = {steps}: allowed range is 1 or more")
        steps = int(steps)
    try:
        start_text = (
            None if start is None else json.dumps(_record_of(start), default=_plain, allow_nan=False)
        )
    except ValueError:
        raise SceneError("start: a value that is not a finite number (NaN or infinity)") from None
    text, profile = _in_thread(_cellad.solve, pairs, si_pairs, method, tol, steps, start_text)
    record = json.loads(text)
    return Solution(record, profile)


# What a stop's reason begins with, as the command line words it: its name as a value.
_REASONS = [
    ("the contact vanishes", "contact_vanished"),
    ("the groups leave the model's domain", "outside_domain"),
    ("the contact became too small", "small_contact"),
    ("the solution runs off", "runaway"),
    ("the branch could not start", "start"),
    ("the step fell below ds_min", "step_too_small"),
    ("max_points = ", "max_points"),
    ("no progress", "stalled"),
    ("the residual cannot be lowered", "residual_floor"),
    ("a solve failed", "solve"),
]


class Stop(str):
    """How a branch ended: its sentence (this string, as summary.json has it), and as
    values `kind` ("reached", "stopped" at a boundary of the admissible region, or
    "failed" for a numerical reason), `param` and `value` (where it stopped or failed; None
    where it reached its end or failed before its start), `why` (the sentence's reason)
    and `reason`, the reason's name: "invalid" (a validity condition, named in
    `condition`), "contact_vanished", "outside_domain", "small_contact", "runaway",
    "start", "step_too_small", "max_points", "stalled", "residual_floor" or "solve"."""

    kind: str
    param: Optional[str]
    value: Optional[float]
    why: Optional[str]
    reason: Optional[str]
    condition: Optional[str]

    def __new__(cls, sentence: str) -> "Stop":
        stop = super().__new__(cls, sentence)
        stop.param = stop.value = stop.why = stop.reason = stop.condition = None
        if sentence == "reached":
            stop.kind = "reached"
            return stop
        # "stopped at X = v: why", "failed after X = v: why" or "failed: why".
        for kind, start in (("stopped", "stopped at "), ("failed", "failed after ")):
            if sentence.startswith(start):
                place, _, stop.why = sentence[len(start) :].partition(": ")
                stop.param, _, value = place.partition(" = ")
                stop.kind, stop.value = kind, float(value)
                break
        else:
            stop.kind, _, stop.why = sentence.partition(": ")
        why = stop.why or ""
        stop.reason = next((name for start, name in _REASONS if why.startswith(start)), None)
        if stop.kind == "stopped" and stop.reason is None and why.endswith(")"):
            # A validity condition: "<what fails> (<its name>)".
            stop.reason, stop.condition = "invalid", why[why.rindex("(") + 1 : -1]
        return stop


class Branch:
    """One computed branch of a sweep.

    `points`: a DataFrame, one row per point (the groups, then every observable and
    identity, `valid`; in SI also the swept SI input and the observables in SI, named with
    their units as in the data file: `rho_l [m⁻²]`, `F_ad [N]`); `events`: the kinks,
    folds, validity boundaries (each a dict with its `kind`, `value`, `bracket` and
    fields); `marks`: the solutions at the marks (dicts); `stop`: how the branch ended, a
    `Stop` (its sentence, "reached" where it reached its end, with its kind, place and
    reason as values); `param`, `log`, `name`; `record`: the branch's summary.json
    object.
    On an SI branch an event's `value` is the swept SI input's (the `... [unit]` column),
    its `params` and the points' group columns dimensionless.
    """

    def __init__(self, record: Dict[str, Any]):
        self.record = record
        self.name: str = record["name"]
        self.param: str = record["param"]
        self.log: bool = record["log"]
        self.events: List[Dict[str, Any]] = record["events"]
        self.marks: List[Dict[str, Any]] = record["marks"]
        self.stop: Stop = Stop(record["stop"])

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
                # As the data file has them: the swept SI input, then the observables.
                si, units = p["si"], _units()
                if self.param in si["inputs"]:
                    name = self.param
                    row[f"{name} [{units['inputs'][name]}]"] = si["inputs"][name]
                for key, value in si.items():
                    if key != "inputs":
                        row[f"{key} [{units['observables'][key]}]"] = value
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


def _path(where: str, path: Any) -> str:
    """A path (str, bytes or path-like) as a str the file system can hold."""
    if not isinstance(path, (str, bytes, os.PathLike)):
        raise TypeError(f"{where}: a path, not {type(path).__name__}")
    text = os.fsdecode(os.fspath(path))
    try:
        os.fsencode(text)
    except UnicodeEncodeError as e:
        raise SceneError(f"{where}: {text!r} is not a path the file system can hold ({e.reason})") from None
    return text


def _plain(value: Any) -> Any:
    """NumPy scalars and arrays as the JSON data they hold."""
    if isinstance(value, np.bool_):
        return bool(value)
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, np.floating):
        return float(value)  # (a long double's item() is a long double again)
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} {value!r} is not scene data (numbers, strings, lists, dicts)")


def sweep(
    scene: Union[str, os.PathLike, Mapping[str, Any]],
    out: Optional[Union[str, os.PathLike]] = None,
    progress: bool = False,
    resume: bool = False,
) -> SweepResult:
    """Run a scene: a path to a scene file, or the scene as Python data (the JSON of a
    scene file, as dicts and lists; NumPy numbers and arrays are taken as numbers and
    lists).

    `out=None` writes nothing. A directory receives the command line's files, durable as
    `cellad-cont sweep --out` writes them: the directory is locked against a second run,
    each finished job is journaled and its data files written as it finishes, summary.json
    last; files of an earlier run are replaced, others kept (a warning names them).
    `resume=True` continues a run that was interrupted there (Ctrl-C, a killed process),
    to the same bytes as an uninterrupted one.

    Raises SceneError (naming the file and the key) for bad input, before anything is
    computed or written; a branch that stops short is not an error: its `stop` says why.
    Ctrl-C raises KeyboardInterrupt: the running jobs end before their next step (within
    about a second; a bending branch still finding its start, a solve that cannot be cut,
    when it has found it: at kappa_b = 1e-6 that is seconds); without `out` nothing is
    kept, with it the finished jobs are on disk and the message says how to resume. A
    second Ctrl-C stops the waiting (the run then ends in the background, holding `out`
    until it has left it resumable). `progress=True` shows the points found and the
    jobs finished on one line of stderr while it runs.
    """
    if isinstance(scene, Mapping):
        try:
            text = json.dumps(scene, default=_plain, allow_nan=False)
        except ValueError as e:
            raise SceneError(f"<scene>: {e} (a scene holds finite numbers only)") from None
        file, shown = "<scene>", "scene"
    elif isinstance(scene, (str, bytes, os.PathLike)):
        path = _path("scene", scene)
        if path.lstrip().startswith("{") and not os.path.exists(path):
            raise SceneError(
                "scene: JSON text, where a path or a dict is taken: pass json.loads(text)"
            )
        # Read as the command line reads it: a regular file only, bounded in size.
        text, file = _cellad.read_scene(path)
        shown = repr(path)
    else:
        raise TypeError(f"scene: a path or a dict, not {type(scene).__name__}")
    if out is None and resume:
        raise SceneError("resume=True continues a run in its output directory: give out=")
    target = None if out is None else _path("out", out)
    counter = _cellad.prepare(text, file)
    name = json.loads(text).get("name", file)  # (the scene was checked: it parses)
    line = _ProgressLine(str(name), counter) if progress else None
    hint = f"cellad.sweep({shown}, out={target!r}, resume=True)"
    summary, notes = _in_thread(
        _cellad.sweep,
        text,
        file,
        counter,
        target,
        bool(resume),
        hint,
        on_wait=line,
        on_interrupt=counter.stop,
        abandoned=(
            "the sweep was left stopping in the background"
            + ("" if target is None else f": it holds {target} until it has left it resumable, then {hint} continues it")
        ),
    )
    if line is not None:
        line(final=True)
    for note in notes:
        word, _, said = note.partition(": ")
        warnings.warn(said if word in ("note", "warning") else note, stacklevel=2)
    return SweepResult(json.loads(summary), target)


def groups(si: Optional[Mapping[str, float]] = None) -> Dict[str, Any]:
    """The SI inputs (the physical state of MODEL.md §10, changed by `si`), the groups
    they give, and the scales back to SI: `{"inputs": ..., "groups": ..., "scales": ...}`
    as `cellad-cont groups --json` prints it."""
    pairs = [] if si is None else _pairs("si", si)
    return json.loads(_cellad.groups(pairs))


_UNITS: Optional[Dict[str, Dict[str, str]]] = None


def _units() -> Dict[str, Dict[str, str]]:
    global _UNITS
    if _UNITS is None:
        _UNITS = json.loads(_cellad.units())
    return _UNITS


def units() -> Dict[str, Dict[str, str]]:
    """The SI units as the data files name their columns: `{"inputs": {"rho_l": "m⁻²",
    ...}, "observables": {"F_ad": "N", ...}}`."""
    return {k: dict(v) for k, v in _units().items()}
