"""The native module of cellad (Rust, through PyO3): JSON text in the command line's
schema, which the package parses. Every call releases the GIL."""

from typing import List, Optional, Tuple, final

__version__: str

class SceneError(ValueError):
    """Bad input: a scene, a group or an SI input out of its range, with the key path."""

class SolveError(RuntimeError):
    """No solution was found, or a run failed."""

def solve(
    groups: List[Tuple[str, float]],
    si: Optional[List[Tuple[str, float]]],
    method: str,
    tol: Optional[float] = None,
    steps: Optional[int] = None,
    start: Optional[str] = None,
) -> Tuple[str, str]:
    """`cellad-cont solve --json` at the groups (or SI inputs; on those of `start`, a
    point's record as JSON, from which Newton starts): its JSON, and the profile as
    the command line's profile CSV."""

@final
class Progress:
    """A sweep's progress while it runs."""

    @property
    def points(self) -> int: ...
    @property
    def finished(self) -> int: ...
    @property
    def jobs(self) -> int: ...
    def stop(self) -> None:
        """Ask the run to stop: no job begins after this, and those running end before
        their next step. Without an output directory nothing is written; with one the
        finished jobs are on disk, resumable."""

def read_scene(path: str) -> Tuple[str, str]:
    """A scene file's text, read as the command line reads it (a regular file, bounded
    in size, UTF-8), and its name as messages give it."""

def prepare(text: str, file: str) -> Progress:
    """Check the scene `text` and make the counter its run reports to."""

def sweep(
    text: str,
    file: str,
    progress: Progress,
    out: Optional[str] = None,
    resume: bool = False,
    resume_hint: str = "",
) -> Tuple[str, List[str]]:
    """Run the scene `text` (named `file` in messages), reporting to `progress`: its
    summary.json and the run's notes. With `out`, the command line's durable sweep into
    that directory (`resume`: continue an interrupted one; `resume_hint` says how)."""

def groups(si: List[Tuple[str, float]]) -> str:
    """`cellad-cont groups --json` for the SI inputs `si` on the defaults."""

def units() -> str:
    """The SI units of the inputs and observables, as JSON."""
