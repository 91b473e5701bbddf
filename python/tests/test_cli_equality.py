"""Python results equal the CLI's bit for bit (issue 29, "what must hold").

A run: every value of every trace row, formatted as the CLI formats it (`{x:.9e}`, Rust's
correctly rounded shortest-digit format; Python's `%.9e` rounds the same way), reads back to
the same float as the CLI's trace.csv field; every summary value equals summary.json's (both
are serde_json's shortest round-trip text) except the wall-clock fields. A linear model: the
JSON equals `linearize --json`'s, and the A, B, C, D arrays equal its matrices exactly. No
tolerance anywhere: the same code on the same input is deterministic (tests/suite/determinism.rs).
"""

import csv
import json
import math
import pathlib
import subprocess

import numpy as np
import pytest

import pneumatic_teleop as pt

from conftest import ROOT, SCENARIOS, run_cli

#: Summary fields that measure the wall clock, not the simulation.
WALL_FIELDS = {"wall_time_s", "real_time_factor"}

SHIPPED = sorted(
    str(p.relative_to(ROOT)) for p in SCENARIOS.rglob("*.toml")
)


def untimed(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in WALL_FIELDS}


def same_float(cli_field: str, x: float) -> bool:
    a, b = float(cli_field), float(f"{x:.9e}")
    return (math.isnan(a) and math.isnan(b)) or a == b


def assert_trace_equal(csv_path: pathlib.Path, trace: pt.Trace) -> None:
    with open(csv_path, newline="") as f:
        rows = list(csv.reader(f))
    assert rows[0] == pt.TRACE_COLUMNS
    assert len(rows) - 1 == trace.rows, csv_path
    for i, row in enumerate(rows[1:]):
        for j, field in enumerate(row):
            x = trace.array[i, j]
            assert same_float(field, x), f"{csv_path} row {i} {pt.TRACE_COLUMNS[j]}: {field} vs {x!r}"


@pytest.mark.parametrize("scenario", SHIPPED)
def test_run_equals_cli(cli, tmp_path, scenario):
    out = tmp_path / "out"
    # The CLI in its own process while the Python run (GIL released) goes on in this one.
    cli_run = subprocess.Popen(
        [str(cli), "run", scenario, "--out", str(out)],
        cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )
    r = pt.run(pt.load_scenario(scenario), progress=False)
    _, stderr = cli_run.communicate()
    # A scenario that diverges still writes its files and exits non-zero: compare either way.
    assert (out / "summary.json").is_file(), stderr
    assert untimed(r.summary) == untimed(json.loads((out / "summary.json").read_text()))
    assert_trace_equal(out / "trace.csv", r.trace)
    for name, ch in r.channels.items():
        if name == r.channel:
            continue
        assert_trace_equal(out / f"trace_{name}.csv", ch.trace)
        cli_sum = json.loads((out / f"summary_{name}.json").read_text())
        assert untimed(ch.summary) == untimed(cli_sum)
    if r.felt is not None:
        assert_vectors_equal(out / "trace_all.csv", r)


def assert_vectors_equal(path: pathlib.Path, r: pt.RunResult) -> None:
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == r.felt.shape[0]
    names = [k for k in rows[0] if k.startswith(("felt", "contact", "e_vector"))]
    assert names, rows[0].keys()
    for i, row in enumerate(rows):
        felt = [row[k] for k in names if k.startswith("felt")]
        contact = [row[k] for k in names if k.startswith("contact")]
        for a, b in zip(felt, r.felt[i]):
            assert same_float(a, b), (i, a, b)
        for a, b in zip(contact, r.contact[i]):
            assert same_float(a, b), (i, a, b)
        assert same_float(row["e_vector"], r.e_vector[i]), i


LINEARIZE = ["urdf/teleop_5m.urdf", "assets/scenarios/wall_5m.toml", "urdf/teleop_15m.urdf"]


@pytest.mark.parametrize("source", LINEARIZE)
@pytest.mark.parametrize("timing", ["sampled", "continuous"])
def test_linearize_equals_cli_json(cli, source, timing):
    p = run_cli(cli, "linearize", source, "--json", "--timing", timing)
    assert p.returncode == 0, p.stderr
    want = json.loads(p.stdout)
    lin = pt.linearize(pt.load_scenario(source), timing=timing, progress=False)
    assert lin.data == want
    for key, m in [("a", lin.A), ("b", lin.B), ("c", lin.C), ("d", lin.D)]:
        assert m.dtype == np.float64
        assert np.array_equal(m, np.array(want[key], dtype=float).reshape(m.shape)), key
    assert lin.states == [(s["name"], s["unit"]) for s in want["states"]]
    assert lin.margins == want["margins"]


def test_calibrate_equals_cli_json(cli):
    # One parameter, one target: a fit of a few Levenberg–Marquardt steps on the lumped 5 m rig.
    args = ["--fit", "reservoir.supply.pressure", "--target", "p_eq_bar=4.0"]
    p = run_cli(cli, "calibrate", "urdf/teleop_5m.urdf", *args, "--json")
    assert p.returncode == 0, p.stderr
    rep = pt.calibrate(pt.load_scenario("urdf/teleop_5m.urdf"),
                       fit=["reservoir.supply.pressure"], targets=["p_eq_bar=4.0"],
                       progress=False)
    assert rep == json.loads(p.stdout)
