"""The Python API's own behaviour: stepping equals the run, traces as arrays and DataFrames,
multi-axis channels and vectors, the GIL released during long calls, the map and calibration."""

import os
import re
import threading

import numpy as np
import pytest

import pneumatic_teleop as pt

WALL = "assets/scenarios/wall_5m.toml"
GANTRY = "assets/scenarios/multi_axis/gantry_diagonal_5m.toml"


def short(path, duration=0.2):
    """The scenario with a shorter duration (the same steps from t = 0: a prefix of the run)."""
    text = open(path).read()
    text, n = re.subn(r"(?m)^duration = .*$", f"duration = {duration}", text, count=1)
    assert n == 1
    return pt.scenario_from_str(text, path, os.path.dirname(path))


@pytest.mark.parametrize("path", [WALL, GANTRY])
def test_stepping_from_python_equals_the_run(path):
    # Simulation.step() is the runner's step: with an output row per output period the run's
    # trace is every k-th collected row, bit for bit (the same code, deterministic).
    sc = short(path)
    r = pt.run(sc, progress=False)
    sim = pt.Simulation(sc)
    n = round(sc.duration / sc.physics_step)
    for _ in range(n // 2):
        sim.step()
    sim.step(n - n // 2)
    assert sim.steps == n and sim.time == pytest.approx(n * sc.physics_step, rel=1e-12)
    # The run keeps the row at t = 0 and then every output period's.
    every = (sim.trace().rows - 1) // (r.trace.rows - 1)
    assert every >= 1 and (r.trace.rows - 1) * every == sim.trace().rows - 1
    for name, ch in r.channels.items():
        got = sim.trace(name).array[::every]
        assert np.array_equal(got, ch.trace.array, equal_nan=True), name
    # state() is the current row: the last one collected.
    state = np.array([sim.state()[c] for c in pt.TRACE_COLUMNS])
    assert np.array_equal(state, sim.trace().array[-1], equal_nan=True)


def test_trace_columns_and_dataframe():
    r = pt.run(short(WALL), progress=False)
    t = r.trace
    assert list(t) == pt.TRACE_COLUMNS and t["t_s"][0] == 0.0
    assert t["x_slave_m"].dtype == np.float64 and t["x_slave_m"].shape == (t.rows,)
    # Pressures are absolute: above 0 and below the 7.01325 bar supply plus round-off.
    assert np.all(t["p_m1_pa"] > 0) and np.all(t["p_m1_pa"] < 7.02e5)
    pd = pytest.importorskip("pandas")
    df = t.to_dataframe()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == pt.TRACE_COLUMNS
    assert np.array_equal(df["f_hand_n"].to_numpy(), t["f_hand_n"])


def test_multi_axis_channels_and_world_vectors():
    r = pt.run(short(GANTRY, 0.5), progress=False)
    assert len(r.channels) >= 2 and r.felt.shape == (r.trace.rows, 3)
    # The felt vector is Σ_c f_hand,c · a_m,c (scenario/vector.rs): recomputed here from the
    # per-channel traces and axes, it agrees to round-off of a 2-3 term sum (1e-12 relative).
    felt = sum(np.outer(c.trace["f_hand_n"], c.master_axis) for c in r.channels.values())
    contact = sum(np.outer(c.trace["f_contact_n"], c.slave_axis) for c in r.channels.values())
    scale = max(1.0, np.abs(felt).max())
    assert np.allclose(r.felt, felt, rtol=0, atol=1e-12 * scale)
    assert np.allclose(r.contact, contact, rtol=0, atol=1e-12 * max(1.0, np.abs(contact).max()))
    assert r.summary["vector"]["channels"] == list(r.channels)


def test_long_calls_release_the_gil():
    # While a run holds the GIL no other Python thread runs; released, the main thread keeps
    # counting. 1 s of simulation takes ≥ 50 ms; a thread switch every 5 ms (the default
    # switch interval) would let a GIL-holding call through at most ~20 iterations.
    sc = short(WALL, 1.0)
    done = []
    t = threading.Thread(target=lambda: done.append(pt.run(sc, progress=False)))
    count = 0
    t.start()
    while t.is_alive():
        count += 1
    t.join()
    assert done and count > 1000, count


def test_progress_callable_sees_the_fraction():
    seen = []
    pt.run(short(WALL), progress=seen.append)
    assert seen and seen == sorted(seen) and 0 < seen[-1] <= 1.0


def test_stability_map_at_the_operating_point_agrees_with_the_linear_model():
    # A 1 x 1 map at the rig's own gains is the linearisation's margin at those gains (the same
    # loop and frequency grid): equal to the last digit.
    sc = pt.load_scenario("urdf/teleop_5m.urdf")
    lin = pt.linearize(sc, progress=False)
    kp, ks = lin["kp_v_per_pa"], lin["ks_n_per_m"]
    m = pt.stability_map(sc, [kp, 2 * kp], [ks], progress=False)
    assert m.phase_margin_deg.shape == (2, 1) and m.operating_point == (kp, ks)
    assert m.phase_margin_deg[0, 0] == pytest.approx(lin.margins["phase_margin_deg"], rel=1e-9)
    assert bool(m.closed_loop_stable[0, 0]) == lin.closed_loop_stable
    with pytest.raises(pt.ParameterError):
        pt.stability_map(sc, [-1.0], [ks], progress=False)


def test_calibration_reports_as_the_cli_does():
    sc = pt.load_scenario("urdf/teleop_5m.urdf")
    rep = pt.calibrate(sc, fit=["reservoir.supply.pressure"],
                       targets={"p_eq_bar": 4.0}, progress=False)
    # One parameter, one target it controls: the fit meets it (P_eq is set by the supply,
    # eq. 17); the stopping rule's tolerance is far below 1e-3 bar.
    (t,) = rep["targets"]
    assert t["after"] == pytest.approx(4.0, abs=1e-3)
    with pytest.raises(pt.CalibrationError):
        pt.calibrate(sc, targets=["no_such_metric=1"], progress=False)


def test_suite_reports_what_the_run_gives(tmp_path):
    # A one-scenario suite without sweeps: its scenario's summary is the run's (but the wall
    # clock), and suite.md is written.
    d = tmp_path / "scenarios"
    d.mkdir()
    rig = os.path.abspath("urdf/teleop_5m.urdf")
    text = open(WALL).read().replace('rig = "../../urdf/teleop_5m.urdf"', f"rig = {rig!r}")
    text = re.sub(r"(?m)^duration = .*$", "duration = 0.5", text, count=1)
    (d / "wall.toml").write_text(text)
    rep = pt.suite(d, tmp_path / "out", traces=False, sweeps=False, progress=False)
    (s,) = rep["scenarios"]
    run = pt.run(pt.load_scenario(d / "wall.toml"), progress=False)
    untimed = lambda x: {k: v for k, v in x.items() if k not in ("wall_time_s", "real_time_factor")}  # noqa: E731
    assert s["name"] == "wall" and untimed(s["summary"]) == untimed(run.summary)
    assert (tmp_path / "out" / "suite.md").is_file()
    # An output folder that is a file: an OutputError naming it, nothing run.
    (tmp_path / "file").write_text("")
    with pytest.raises(pt.OutputError) as ei:
        pt.suite(d, tmp_path / "file" / "out", traces=False, sweeps=False, progress=False)
    assert ei.value.file == str(tmp_path / "file" / "out") and ei.value.path == ei.value.file
