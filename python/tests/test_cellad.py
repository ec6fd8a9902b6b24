"""The Python package against the command line: bit-identical results on the same
inputs, the CLI's messages as exceptions, the GIL released, Ctrl-C honoured."""

import json
import os
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import cellad

ROOT = Path(__file__).resolve().parents[2]
CLI = os.environ.get("CELLAD_CLI", str(ROOT / "target" / "release" / "cellad-cont"))


def cli(*args):
    """Run the command line: (exit code, stdout, stderr)."""
    p = subprocess.run([CLI, *args], capture_output=True, text=True, cwd=ROOT)
    return p.returncode, p.stdout, p.stderr


def without_timing(record):
    """A solve's record without its wall time, which varies run to run."""
    return {k: v for k, v in record.items() if k != "wall_ms"}


@pytest.mark.parametrize(
    "groups,sets",
    [
        ({"rho_l": 0.5}, ["--set", "rho_l=0.5"]),
        ({"rho_l": 1.0, "kappa": 0.3, "zeta": 0.2}, ["--set", "rho_l=1", "--set", "kappa=0.3", "--set", "zeta=0.2"]),
        ({"kappa_b": 1.3696e-3}, ["--set", "kappa_b=1.3696e-3"]),
    ],
)
def test_a_solve_is_bit_identical_to_the_command_lines(groups, sets):
    code, out, err = cli("solve", "--json", *sets)
    assert code == 0, err
    s = cellad.solve(**groups)
    assert without_timing(s.record) == without_timing(json.loads(out))
    assert s.valid and s.violations == []
    assert s.F_ad == json.loads(out)["F_ad"]


def test_a_solve_in_si_is_bit_identical_and_has_its_si_values():
    code, out, err = cli("solve", "--json", "--si", "rho_l=5e16")
    assert code == 0, err
    s = cellad.solve(si={"rho_l": 5e16})
    assert without_timing(s.record) == without_timing(json.loads(out))
    assert s.si["F_ad"] > 0 and s.params["rho_l"] == 0.5


def test_the_profile_is_a_table_along_phi_with_the_csv_columns():
    s = cellad.solve(rho_l=0.5)
    p = s.profile()
    assert list(p.columns) == "phi,u,h,lambda,mu,tau,rho,f_b,J,J_sp,J_e".split(",")
    phi = np.asarray(p["phi"])
    assert phi[0] == 0.0 and abs(phi[-1] - np.pi) < 1e-12 and np.all(np.diff(phi) >= 0)
    bent = cellad.solve(kappa_b=1.3696e-3).profile()
    carried = np.asarray(bent["carried_force"]) - np.asarray(bent["carried_load"])
    assert np.max(np.abs(carried)) < 1e-8
    # In SI, the SI columns of an SI scene's profile CSVs: lengths times 2 r0.
    si = cellad.solve(si={"rho_l": 1e17}).profile()
    header = (ROOT / "output" / "physical-ligand" / "rho_l-mark1.csv").read_text().splitlines()[0]
    assert list(si.columns) == header.split(",")
    length = cellad.groups(si={"rho_l": 1e17})["scales"]["length"]
    assert list(si["u [m]"]) == [u * length for u in si["u"]]


def test_the_ligand_sweep_is_the_command_lines_summary_point_by_point():
    committed = json.loads((ROOT / "output" / "ligand" / "summary.json").read_text())
    r = cellad.sweep(ROOT / "sweeps" / "ligand.json")
    assert r.summary == committed
    b = r.branches["rho_l"]
    assert b.reached and len(b.points) == len(committed["branches"][0]["points"])
    kink = b.kinks()[0]
    assert abs(kink["value"] - 0.98866049843) < 1e-10
    assert list(b.points["F_ad"]) == [p["F_ad"] for p in committed["branches"][0]["points"]]


def test_a_sweep_from_a_dict_writes_the_command_lines_files():
    scene = json.loads((ROOT / "sweeps" / "kink-debye.json").read_text())
    with tempfile.TemporaryDirectory() as d:
        r = cellad.sweep(scene, out=d)
        written = sorted(os.listdir(d))
        assert written == sorted(r.summary["files"])
        for name in written:
            if name != "timing.json":
                assert (Path(d) / name).read_bytes() == (ROOT / "output" / "kink-debye" / name).read_bytes(), name


def test_a_map_is_an_array_with_its_axes():
    scene = {
        "name": "m",
        "params": {"gamma": 6.283185307179586e-4},
        "branches": [],
        "maps": [
            {
                "name": "f",
                "of": "solution",
                "quantity": "F_ad",
                "x": {"param": "rho_l", "from": 0.5, "to": 1.5, "n": 3},
                "y": {"param": "kappa", "from": 0.025, "to": 0.05, "n": 2},
            }
        ],
    }
    m = cellad.sweep(scene).maps["f"]
    assert m.values.shape == (2, 3) and list(m.x) == [0.5, 1.0, 1.5]
    direct = cellad.solve(rho_l=1.0, kappa=0.05, gamma=6.283185307179586e-4)
    assert abs(m.values[1, 1] - direct.F_ad) < 1e-8


def test_groups_are_the_command_lines():
    code, out, err = cli("groups", "--json", "--si", "rho_l=1e17")
    assert code == 0, err
    assert cellad.groups(si={"rho_l": 1e17}) == json.loads(out)


def test_bad_input_raises_a_scene_error_with_the_command_lines_message():
    with tempfile.TemporaryDirectory() as d:
        path = Path(d) / "bad.json"
        path.write_text(json.dumps({"name": "bad", "branches": [{"param": "rho_x", "from": 0, "to": 1}]}))
        code, _, err = cli("sweep", str(path), "--out", str(Path(d) / "out"))
        assert code == 2
        with pytest.raises(cellad.SceneError) as e:
            cellad.sweep(path)
        assert isinstance(e.value, ValueError)
        assert err.strip() == f"error: {e.value}"
        assert "branches[0].param" in str(e.value)
    with pytest.raises(cellad.SceneError, match="rho_l = -1: allowed range"):
        cellad.solve(rho_l=-1)
    with pytest.raises(cellad.SceneError, match="not a group"):
        cellad.solve(rho_x=1)


def test_a_failed_solve_raises_a_solve_error():
    # Binding so strong that no shot with a contact survives (the CLI fails too).
    code, _, err = cli("solve", "--set", "gamma=1e12")
    assert code == 1, err
    with pytest.raises(cellad.SolveError):
        cellad.solve(gamma=1e12)


def test_two_solves_in_two_threads_overlap_in_time():
    spans = []

    def work():
        start = time.perf_counter()
        cellad.solve(kappa_b=1e-5)
        spans.append((start, time.perf_counter()))

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    (a0, a1), (b0, b1) = spans
    assert max(a0, b0) < min(a1, b1), spans


def interrupted(script):
    """Run `script` (which prints 'started', then sweeps) in a Python of its own, send it
    SIGINT a second after it started: (seconds until it said 'interrupted', its stdout)."""
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "started"
    time.sleep(1.0)
    sent = time.perf_counter()
    p.send_signal(signal.SIGINT)
    assert p.stdout.readline().strip() == "interrupted"
    took = time.perf_counter() - sent
    # Read through the pipe's buffer (communicate with a timeout reads past it).
    rest = p.stdout.read()
    assert p.wait(timeout=60) == 3, rest
    return took, rest


def test_ctrl_c_during_a_long_sweep_raises_keyboard_interrupt_promptly():
    script = (
        "import cellad, sys, time\n"
        "print('started', flush=True)\n"
        "try:\n"
        f"    cellad.sweep({str(ROOT / 'sweeps' / 'map-bending.json')!r})\n"
        "except KeyboardInterrupt as e:\n"
        "    print('interrupted', flush=True)\n"
        "    print(e, flush=True)\n"
        "    sys.exit(3)\n"
    )
    took, said = interrupted(script)
    assert took < 1.0
    assert "the sweep was stopped; nothing was written" in said


def test_ctrl_c_with_an_output_directory_leaves_a_run_that_resumes_to_the_same_bytes():
    with tempfile.TemporaryDirectory() as d:
        out_dir = Path(d) / "out"
        scene = ROOT / "sweeps" / "map-bending.json"
        script = (
            "import cellad, sys\n"
            "print('started', flush=True)\n"
            "try:\n"
            f"    cellad.sweep({str(scene)!r}, out={str(out_dir)!r})\n"
            "except KeyboardInterrupt as e:\n"
            "    print('interrupted', flush=True)\n"
            "    print(e, flush=True)\n"
            "    sys.exit(3)\n"
        )
        took, said = interrupted(script)
        # The running jobs ended before their next step, and the directory was left
        # consistent: finished jobs journaled, no lock, no temporary file.
        assert took < 1.5
        assert "jobs had finished and are on disk" in said and "resume=True" in said
        left = sorted(os.listdir(out_dir))
        assert ".cellad-cont.journal" in left and ".cellad-cont.lock" not in left, left
        assert not [n for n in left if n.startswith(".cellad-cont-tmp")], left
        # A second run without resume is refused nothing; with resume it completes the
        # first, to the committed bytes.
        with pytest.warns(UserWarning, match="rows stopped before the end"):
            r = cellad.sweep(scene, out=out_dir, resume=True)
        assert r.maps["F_ad-rho_l-kappa_b"].values.shape == (41, 41)
        committed = ROOT / "output" / "map-bending"
        for name in sorted(os.listdir(committed)):
            if name != "timing.json":
                assert (out_dir / name).read_bytes() == (committed / name).read_bytes(), name
        assert ".cellad-cont.journal" not in os.listdir(out_dir)


def test_an_output_directory_is_taken_as_the_command_line_takes_it():
    scene = ROOT / "sweeps" / "sensitivity.json"
    with tempfile.TemporaryDirectory() as d:
        with pytest.raises(cellad.SceneError, match="empty path"):
            cellad.sweep(scene, out="")
        a_file = Path(d) / "file"
        a_file.write_text("x")
        with pytest.raises(cellad.SceneError, match="is not a directory: choose another out=$"):
            cellad.sweep(scene, out=a_file)
        # Refused before anything is computed: a directory that cannot be made.
        started = time.perf_counter()
        with pytest.raises(cellad.SceneError, match="cannot create output directory"):
            cellad.sweep(ROOT / "sweeps" / "map-bending.json", out=a_file / "below")
        assert time.perf_counter() - started < 0.5
        # A directory holding something else is refused; beside an earlier output, files
        # that no run wrote are kept, and said.
        out_dir = Path(d) / "out"
        out_dir.mkdir()
        (out_dir / "notes.txt").write_text("mine")
        with pytest.raises(cellad.SceneError, match="holds no earlier cellad-cont output"):
            cellad.sweep(scene, out=out_dir)
        (out_dir / "notes.txt").unlink()
        first = cellad.sweep(scene, out=out_dir)
        (out_dir / "notes.txt").write_text("mine")
        with pytest.warns(UserWarning, match="did not write, kept as they are: notes.txt"):
            again = cellad.sweep(scene, out=out_dir)
        assert (out_dir / "notes.txt").read_text() == "mine"
        assert again.summary == first.summary
        with pytest.raises(cellad.SceneError, match="give out="):
            cellad.sweep(scene, resume=True)


def test_the_ligand_figure_example_draws_its_chart():
    with tempfile.TemporaryDirectory() as d:
        out = Path(d) / "ligand.png"
        p = subprocess.run(
            [sys.executable, str(ROOT / "python" / "examples" / "ligand_figure.py"), str(out)],
            capture_output=True,
            text=True,
            env={**os.environ, "MPLBACKEND": "Agg"},
        )
        assert p.returncode == 0, p.stderr
        assert out.stat().st_size > 10_000
        assert "kink at rho_l* = 0.98866" in p.stdout


def test_a_solve_from_a_point_of_a_result_is_the_command_lines_solve_from():
    code, out, err = cli(
        "solve", "--json", "--from", "output/ligand/summary.json", "--branch", "rho_l",
        "--point", "20", "--set", "rho_l=1.5",
    )
    assert code == 0, err
    committed = json.loads((ROOT / "output" / "ligand" / "summary.json").read_text())
    point = committed["branches"][0]["points"][20]
    s = cellad.solve(start=point, rho_l=1.5)
    expected = json.loads(out)
    assert s.route == "from the start" and expected["route"].startswith("from point 20")
    drop = lambda r: {k: v for k, v in without_timing(r).items() if k != "route"}
    assert drop(s.record) == drop(expected)
    again = cellad.solve(start=s, rho_l=1.6)
    assert again.params["rho_l"] == 1.6 and again.params["gamma"] == point["params"]["gamma"]
    with pytest.raises(cellad.SceneError, match="start: point 0 of branch start has no lambda_B"):
        cellad.solve(start={"params": point["params"]})


def test_progress_is_shown_only_when_asked(capfd):
    quiet = cellad.sweep(ROOT / "sweeps" / "ligand.json")
    assert capfd.readouterr().err == ""
    shown = cellad.sweep(ROOT / "sweeps" / "ligand.json", progress=True)
    err = capfd.readouterr().err
    assert err.endswith("\n") and "ligand: " in err and "1 of 1 jobs" in err
    assert shown.summary == quiet.summary


def test_errors_pickle_and_cross_a_forked_process_pool():
    import multiprocessing
    import pickle

    error = pickle.loads(pickle.dumps(cellad.SceneError("rho_l = -1: allowed range is >= 0")))
    assert type(error) is cellad.SceneError and str(error) == "rho_l = -1: allowed range is >= 0"
    assert repr(cellad.SceneError).startswith("<class 'cellad.SceneError'")
    # Used before the fork: the child must not wait on the parent's worker threads.
    parent = cellad.solve(rho_l=0.5)
    context = multiprocessing.get_context("fork")
    with context.Pool(2) as pool:
        children = pool.map(_f_ad, [0.5, -1.0], chunksize=1)
    assert children[0] == parent.F_ad
    assert type(children[1]) is cellad.SceneError


def _f_ad(rho_l):
    """F_ad at rho_l, or the error (pickled back to the parent)."""
    try:
        return cellad.solve(rho_l=rho_l).F_ad
    except cellad.SceneError as e:
        return e


def test_inputs_are_checked_as_the_command_line_checks_them():
    with pytest.raises(TypeError, match="rho_l = '0.5': a number is needed"):
        cellad.solve(rho_l="0.5")
    with pytest.raises(TypeError, match="si: a dict"):
        cellad.solve(si=[("rho_l", 1e17)])
    with pytest.raises(cellad.SceneError, match='steps applies to method="rk4"'):
        cellad.solve(steps=100)
    with pytest.raises(cellad.SceneError, match='tol applies to method="adaptive"'):
        cellad.solve(method="rk4", tol=1e-8)
    with pytest.raises(cellad.SceneError, match="steps = -1"):
        cellad.solve(method="rk4", steps=-1)
    # The command line's flags are said as the keywords that say the same.
    with pytest.raises(cellad.SceneError, match='^method="rk4": not supported with bending'):
        cellad.solve(kappa_b=1e-3, method="rk4", steps=100)
    # A radius so large that the inflation's numbers overflow: said, not panicked on.
    with pytest.raises(cellad.SceneError, match="not inflated"):
        cellad.groups(si={"R": 1e300})
    # NumPy numbers are numbers, in groups and in a scene.
    assert cellad.solve(rho_l=np.float64(0.5)).F_ad == cellad.solve(rho_l=0.5).F_ad
    scene = json.loads((ROOT / "sweeps" / "sensitivity.json").read_text())
    scene["branches"][0]["to"] = np.float32(scene["branches"][0]["to"]).item()
    as_numpy = dict(scene, branches=[dict(scene["branches"][0], to=np.float64(scene["branches"][0]["to"]))])
    assert cellad.sweep(as_numpy).summary == cellad.sweep(scene).summary
    with pytest.raises(cellad.SceneError, match="json.loads"):
        cellad.sweep(json.dumps(scene))


def test_a_start_far_off_ends_in_a_bounded_time():
    committed = json.loads((ROOT / "output" / "physical-ligand" / "summary.json").read_text())
    point = dict(committed["branches"][0]["points"][5], phi_s=1e-308)
    started = time.perf_counter()
    s = cellad.solve(start=point)
    # Not from the start (it could not be shot to its end): reached as solve reaches it.
    assert s.valid and s.route != "from the start"
    assert time.perf_counter() - started < 5.0


def test_an_si_branch_has_the_data_files_si_columns():
    r = cellad.sweep(ROOT / "sweeps" / "physical-ligand.json")
    points = r.branches["rho_l"].points
    with open(ROOT / "output" / "physical-ligand" / "rho_l.csv", encoding="utf-8") as f:
        header = f.readline().strip().split(",")
        rows = [line.strip().split(",") for line in f]
    si_columns = [c for c in header if "[" in c]
    assert si_columns[:2] == ["rho_l [m⁻²]", "F_ad [N]"]
    for column in si_columns:
        assert list(points[column]) == [float(row[header.index(column)]) for row in rows], column
    # An event's value on an SI branch is the swept SI input's.
    kink = r.branches["rho_l"].kinks()[0]
    assert points["rho_l [m⁻²]"].min() < kink["value"] < points["rho_l [m⁻²]"].max()
    assert cellad.units()["observables"]["F_ad"] == "N"


def test_a_solution_lists_its_observables_and_a_bending_one_its_fluid_solution():
    s = cellad.solve(kappa_b=1.3696e-3)
    assert {"F_ad", "p_f", "edge_reaction", "valid"} <= set(dir(s))
    fluid = s.fluid
    assert isinstance(fluid, cellad.Solution) and fluid.F_ad == s.record["fluid"]["F_ad"]
    assert cellad.solve().fluid is None


def test_a_short_solve_does_not_wait_behind_a_running_sweep():
    sweeping = threading.Thread(target=cellad.sweep, args=(ROOT / "sweeps" / "map-bending.json",))
    sweeping.start()
    time.sleep(0.3)
    s = cellad.solve(rho_l=0.5)
    # Each call has its own worker threads: the solve is back while the sweep runs.
    assert sweeping.is_alive() and s.valid
    sweeping.join()


def test_a_branchs_stop_is_its_sentence_and_its_values():
    for scene in ["ligand", "bending", "physical-bending"]:
        committed = json.loads((ROOT / "output" / scene / "summary.json").read_text())
        for record in committed["branches"]:
            b = cellad.Branch(record)
            assert b.stop == record["stop"]
            if b.stop == "reached":
                assert b.stop.kind == "reached" and b.reached and b.stop.value is None
                continue
            # Where it stopped: the last point's swept value (in SI, its SI input's).
            last = record["points"][-1]
            at = (last.get("si") or {}).get("inputs", last["params"])[b.param]
            assert (b.stop.kind, b.stop.reason, b.stop.param) == ("stopped", "small_contact", b.param)
            assert b.stop.value == at and not b.reached
    failed = cellad.Stop("failed after rho_l = 2: max_points = 500 reached")
    assert (failed.kind, failed.param, failed.value, failed.reason) == ("failed", "rho_l", 2.0, "max_points")
    assert cellad.Stop("failed: the branch could not start: x").reason == "start"


def test_without_pandas_tables_are_dicts_of_arrays():
    script = (
        "import sys; sys.modules['pandas'] = None\n"
        "import cellad, numpy as np\n"
        "p = cellad.solve(rho_l=0.5).profile()\n"
        f"b = cellad.sweep({str(ROOT / 'sweeps' / 'ligand.json')!r}).branches['rho_l'].points\n"
        "assert isinstance(p, dict) and isinstance(p['phi'], np.ndarray) and p['phi'][0] == 0\n"
        "assert isinstance(b, dict) and len(b['F_ad']) == 34\n"
        "print('ok')\n"
    )
    p = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr


def test_a_forked_child_does_not_hold_the_output_directory():
    import multiprocessing

    with tempfile.TemporaryDirectory() as d:
        scene = ROOT / "sweeps" / "kink-map.json"
        sweeping = threading.Thread(target=cellad.sweep, args=(scene,), kwargs={"out": d})
        sweeping.start()
        time.sleep(0.2)
        # Forked while the sweep holds the directory's lock.
        child = multiprocessing.get_context("fork").Process(target=time.sleep, args=(30,))
        child.start()
        try:
            sweeping.join()
            # The child lives on: the directory is free all the same.
            again = cellad.sweep(scene, out=d)
            assert again.maps and child.is_alive()
        finally:
            child.kill()
            child.join()


def test_scene_files_are_read_as_the_command_line_reads_them():
    with tempfile.TemporaryDirectory() as d:
        for path, words in [("/dev/urandom", "not a regular file (a device)")]:
            with pytest.raises(cellad.SceneError, match=words.replace("(", r"\(").replace(")", r"\)")):
                cellad.sweep(path)
        fifo = Path(d) / "fifo"
        os.mkfifo(fifo)
        with pytest.raises(cellad.SceneError, match="a named pipe"):
            cellad.sweep(fifo)
        big = Path(d) / "big.json"
        big.write_text(" " * (2 << 20))
        with pytest.raises(cellad.SceneError, match="larger than the 1048576 bytes"):
            cellad.sweep(big)
        # A directory whose name is not UTF-8, as the command line takes it.
        odd = os.fsdecode(os.fsencode(d) + b"/out\xff")
        cellad.sweep(ROOT / "sweeps" / "sensitivity.json", out=odd)
        assert b"summary.json" in os.listdir(os.fsencode(odd))
    scene = json.loads((ROOT / "sweeps" / "sensitivity.json").read_text())
    longdouble = dict(scene, branches=[dict(scene["branches"][0], to=np.longdouble(scene["branches"][0]["to"]))])
    assert cellad.sweep(longdouble).summary == cellad.sweep(scene).summary
    with pytest.raises(cellad.SceneError, match="beyond the range of a double"):
        cellad.solve(rho_l=10**400)
    with pytest.raises(cellad.SceneError, match="beyond the range of a double"):
        cellad.solve(rho_l=np.longdouble("1e400"))
    # A str no file system holds (a lone surrogate): said, not panicked on.
    for kwargs in [{"scene": "/tmp/x\ud800.json"}, {"scene": ROOT / "sweeps" / "ligand.json", "out": "/tmp/o\ud800"}]:
        with pytest.raises(cellad.SceneError, match="not a path the file system can hold"):
            cellad.sweep(**kwargs)
    point = json.loads((ROOT / "output" / "ligand" / "summary.json").read_text())["branches"][0]["points"][3]
    with pytest.raises(cellad.SceneError, match="not a finite number"):
        cellad.solve(start=dict(point, phi_s=float("nan")))
