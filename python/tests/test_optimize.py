"""The design optimiser from Python (issue 28's `optimize`): the same files as the CLI's, bit for
bit, and a bad spec as an OptimizeError naming its key."""

import os

import pytest

import pneumatic_teleop as pt

from conftest import run_cli


def spec_text(metric: str = "phase_margin_deg") -> str:
    # Two gains, two objectives, the stability constraint; a small search (8 designs, 3
    # generations) and Morris design so the test takes a second.
    rig = os.path.abspath("urdf/teleop_5m.urdf")
    return f"""rig = {rig!r}
timing = "sampled"

[[variable]]
name = "controller.stiffness.kp"
lower = 1e-5
upper = 6e-5

[[variable]]
name = "controller.stiffness.ks"
lower = 1000.0
upper = 4000.0

[[objective]]
metric = "closed_loop_stiffness_n_per_mm"
sense = "maximize"

[[objective]]
metric = "{metric}"
sense = "maximize"

[[constraint]]
metric = "stable"
min = 1.0

[search]
population = 8
generations = 3
seed = 7

[sensitivity]
method = "morris"
trajectories = 2
levels = 4
seed = 3
"""


def test_optimize_writes_what_the_cli_writes(tmp_path, cli):
    spec = tmp_path / "spec.toml"
    spec.write_text(spec_text())
    md = pt.optimize(spec, tmp_path / "py", verify=False, progress=False)
    done = run_cli(cli, "optimize", str(spec), "--out", str(tmp_path / "cli"), "--no-verify")
    assert done.returncode == 0, done.stderr
    # The same search, seed and code: the front and the sensitivity table are the same bytes.
    for name in ("pareto.csv", "sensitivity.csv"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes(), name
    assert md == (tmp_path / "py" / "report.md").read_text()


def test_a_bad_spec_raises_optimize_error_naming_the_key(tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text(spec_text(metric="no_such_metric"))
    with pytest.raises(pt.OptimizeError) as ei:
        pt.optimize(spec, tmp_path / "out", verify=False, progress=False)
    assert ei.value.field == "objective[1].metric" and ei.value.file == str(spec)
    assert not (tmp_path / "out").exists() or not any((tmp_path / "out").iterdir())
