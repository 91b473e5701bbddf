"""Shared fixtures: the repository, the CLI binary (built by cargo if needed) and the Rust
hostile-input corpus exported as JSON by the `suite` test binary."""

import json
import os
import pathlib
import subprocess

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "assets" / "scenarios"


def target_dir() -> pathlib.Path:
    t = os.environ.get("CARGO_TARGET_DIR")
    return pathlib.Path(t) if t else ROOT / "target"


def cargo(*args: str) -> None:
    subprocess.run(["cargo", *args], cwd=ROOT, check=True, stdout=subprocess.DEVNULL)


@pytest.fixture(scope="session")
def cli() -> pathlib.Path:
    """The `pneumatic-teleop` release binary (`cargo build --release`: a no-op when CI's
    `cargo test --release` built it)."""
    cargo("build", "--release", "--bin", "pneumatic-teleop")
    exe = target_dir() / "release" / "pneumatic-teleop"
    assert exe.is_file(), exe
    return exe


@pytest.fixture(scope="session")
def hostile_corpus() -> list:
    """tests/suite/hostile_inputs.rs's table, every input generated, written by its test
    `the_corpus_is_exported_for_the_python_tests` (the suite binary CI's `cargo test
    --release` built)."""
    cargo(
        "test", "--release", "--test", "suite", "--",
        "hostile_inputs::the_corpus_is_exported_for_the_python_tests", "--exact", "--quiet",
    )
    path = target_dir() / "tmp" / "hostile_corpus.json"
    return json.loads(path.read_text())


def run_cli(cli: pathlib.Path, *args: str) -> subprocess.CompletedProcess:
    """Runs the CLI from the repository root, stdout captured."""
    return subprocess.run(
        [str(cli), *args], cwd=ROOT, check=False, capture_output=True, text=True
    )


@pytest.fixture(autouse=True)
def at_root(monkeypatch):
    """Every test runs in the repository root, where the CLI runs: relative paths, and so the
    file labels in summaries and errors, are the same for both."""
    monkeypatch.chdir(ROOT)
