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


def test_ctrl_c_during_a_long_sweep_raises_keyboard_interrupt_promptly_and_writes_nothing():
    with tempfile.TemporaryDirectory() as d:
        out_dir = Path(d) / "out"
        script = (
            "import cellad, sys, time\n"
            "print('started', flush=True)\n"
            "try:\n"
            f"    cellad.sweep({str(ROOT / 'sweeps' / 'map-bending.json')!r}, out={str(out_dir)!r})\n"
            "except KeyboardInterrupt:\n"
            "    print('interrupted', flush=True)\n"
            # The jobs running go on in the background: they must not write either.
            "    time.sleep(3)\n"
            "    sys.exit(3)\n"
        )
        p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, text=True)
        assert p.stdout.readline().strip() == "started"
        time.sleep(1.0)
        sent = time.perf_counter()
        p.send_signal(signal.SIGINT)
        assert p.stdout.readline().strip() == "interrupted"
        assert time.perf_counter() - sent < 1.0
        p.communicate(timeout=30)
        assert p.returncode == 3
        assert not out_dir.exists() or not any(out_dir.iterdir())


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
