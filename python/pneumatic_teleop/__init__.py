"""pneumatic_teleop from Python: the Rust crate's rig, scenarios, runs, linear analysis and
reports, with numpy arrays.

Every computation is the Rust crate's (``pneumatic_teleop._native``, a PyO3 extension): a run
here gives the same bits as ``pneumatic-teleop run``, a linear model the same as
``pneumatic-teleop linearize --json``. Units are SI throughout (m, s, N, Pa absolute, kg/s,
V); gains are K_p in V/Pa and K_s in N/m. Long calls release the GIL and show a tqdm progress
bar when tqdm is importable (``progress=False`` turns it off; a callable ``f(fraction)`` gets
the fraction done instead).

Errors are exceptions under :class:`PneumaticTeleopError` carrying the Rust error's fields as
attributes (``file``, ``element``, ``field``, ``line``, ``column``, ``message``)::

    PneumaticTeleopError
    ├── RigError: RigIoError, RigXmlError, RigTooDeepError, RigInvalidError, RigCircuitError
    ├── ScenarioError: ScenarioIoError, ScenarioTomlError, ScenarioKeyError,
    │                  ScenarioCircuitError, ScenarioReferenceError, TraceError
    ├── OutputError, AnalysisError, CalibrationError, ReportError, OptimizeError
    └── ParameterError (a dotted name that matches nothing, a refused argument)

The design optimiser (:func:`optimize`) writes the same files as ``pneumatic-teleop optimize``.
"""

from __future__ import annotations

import json as _json
import os as _os
from typing import Any, Callable, Dict, Iterator, List, Mapping, Optional, Sequence, Union

import numpy as _np

from . import _native
from ._native import (  # noqa: F401  (re-exported)
    AnalysisError,
    CalibrationError,
    OptimizeError,
    OutputError,
    ParameterError,
    PneumaticTeleopError,
    ReportError,
    RigCircuitError,
    RigError,
    RigInvalidError,
    RigIoError,
    RigTooDeepError,
    RigXmlError,
    ScenarioCircuitError,
    ScenarioError,
    ScenarioIoError,
    ScenarioKeyError,
    ScenarioReferenceError,
    ScenarioTomlError,
    TraceError,
    Rig,
    Scenario,
)

#: Column names of a trace, in order (as ``trace.csv``): SI units in the suffixes.
TRACE_COLUMNS: List[str] = list(_native.TRACE_COLUMNS)

Progress = Union[bool, Callable[[float], Any], None]
PathLike = Union[str, "_os.PathLike[str]"]


# ---- progress -------------------------------------------------------------------------------


class _Bar:
    """A tqdm bar over [0, 1] (or a user callable, or nothing) as a ``f(fraction)`` callable."""

    def __init__(self, progress: Progress, desc: str):
        self._bar = None
        self._fn: Optional[Callable[[float], Any]] = None
        if callable(progress):
            self._fn = progress
        elif progress:
            try:
                from tqdm.auto import tqdm  # type: ignore
            except ImportError:
                return
            self._bar = tqdm(total=100, desc=desc, unit="%", leave=False)

    def __call__(self, fraction: float) -> None:
        if self._fn is not None:
            self._fn(fraction)
        elif self._bar is not None:
            n = int(round(100 * min(max(fraction, 0.0), 1.0)))
            if n > self._bar.n:
                self._bar.update(n - self._bar.n)

    def callback(self) -> Optional[Callable[[float], None]]:
        return self if (self._fn is not None or self._bar is not None) else None

    def __enter__(self) -> "_Bar":
        return self

    def __exit__(self, *exc: Any) -> None:
        if self._bar is not None:
            self._bar.close()


# ---- loading --------------------------------------------------------------------------------


def _apply(sc: Scenario, overrides: Optional[Mapping[str, float]]) -> Scenario:
    for name, value in (overrides or {}).items():
        sc.set_parameter(name, float(value))
    return sc


def load_scenario(path: PathLike, overrides: Optional[Mapping[str, float]] = None) -> Scenario:
    """Loads a scenario file (TOML; a ``.urdf`` rig is wrapped in the CLI's minimal scenario),
    then sets each dotted parameter of ``overrides`` (``*`` = one name segment; SI values)."""
    return _apply(Scenario.load(_os.fspath(path)), overrides)


def scenario_from_str(
    text: str,
    file: str = "<string>",
    base: PathLike = ".",
    overrides: Optional[Mapping[str, float]] = None,
) -> Scenario:
    """Parses scenario TOML text; ``file`` labels errors, ``base`` resolves a relative rig path."""
    return _apply(Scenario.from_str(text, file, _os.fspath(base)), overrides)


def load_rig(path: PathLike) -> Rig:
    """Loads and checks a rig file (URDF with ``<pneumatic_circuit>``)."""
    return Rig.load(_os.fspath(path))


def rig_from_str(text: str, file: str = "<string>") -> Rig:
    """Parses and checks rig text; ``file`` labels errors."""
    return Rig.from_str(text, file)


def params(scenario: Scenario) -> List[Dict[str, Any]]:
    """Every resolved parameter: ``name`` (dotted), ``value`` (SI), ``unit``, ``source`` (as
    ``pneumatic-teleop params --json``)."""
    return _json.loads(scenario.params_json())


# ---- traces and runs ------------------------------------------------------------------------


class Trace(Mapping[str, _np.ndarray]):
    """One channel's trace: a mapping column -> 1-D float64 array (``TRACE_COLUMNS``, SI),
    ``.array`` the (n, 19) rows, ``.to_dataframe()`` a pandas DataFrame."""

    def __init__(self, array: _np.ndarray):
        self.array: _np.ndarray = array
        self._cols = {c: _np.ascontiguousarray(array[:, i]) for i, c in enumerate(TRACE_COLUMNS)}

    def __getitem__(self, key: str) -> _np.ndarray:
        return self._cols[key]

    def __iter__(self) -> Iterator[str]:
        return iter(self._cols)

    def __len__(self) -> int:
        return len(self._cols)

    @property
    def rows(self) -> int:
        """Number of rows (output instants)."""
        return self.array.shape[0]

    def to_dict(self) -> Dict[str, _np.ndarray]:
        """Column -> array."""
        return dict(self._cols)

    def to_dataframe(self) -> Any:
        """The trace as a pandas DataFrame (needs pandas)."""
        import pandas as pd  # type: ignore

        return pd.DataFrame(self._cols)


class ChannelRun:
    """One channel of a run: ``name``, ``master_axis``/``slave_axis`` (world, unit),
    ``trace`` (:class:`Trace`) and ``summary`` (dict, as ``summary[_NAME].json``)."""

    def __init__(self, d: Mapping[str, Any]):
        self.name: str = d["name"]
        self.master_axis = _np.array(d["master_axis"])
        self.slave_axis = _np.array(d["slave_axis"])
        self.trace = Trace(d["trace"])
        self.summary: Dict[str, Any] = _json.loads(d["summary"])


class RunResult:
    """A complete run: ``summary`` (dict, as ``summary.json``), ``trace`` (the scenario
    channel's :class:`Trace`), ``channels`` (name -> :class:`ChannelRun`, the scenario's
    first) and, for a multi-axis rig, ``felt`` and ``contact`` ((n, 3) world force vectors [N]
    per output row) and ``e_vector`` ((n,) ``|F_felt - F_contact| / |F_contact|``, NaN below
    0.01 N of contact); ``None`` for a one-channel rig."""

    def __init__(self, d: Mapping[str, Any]):
        self.summary: Dict[str, Any] = _json.loads(d["summary"])
        runs = [ChannelRun(c) for c in d["channels"]]
        self.channels: Dict[str, ChannelRun] = {c.name: c for c in runs}
        self.channel: str = runs[0].name
        self.trace: Trace = runs[0].trace
        self.felt: Optional[_np.ndarray] = d.get("felt")
        self.contact: Optional[_np.ndarray] = d.get("contact")
        self.e_vector: Optional[_np.ndarray] = d.get("e_vector")


def run(scenario: Scenario, progress: Progress = True) -> RunResult:
    """Runs ``scenario`` to its duration (the code of ``pneumatic-teleop run``), GIL released."""
    with _Bar(progress, "run") as bar:
        return RunResult(_native.run(scenario, bar.callback()))


class Simulation:
    """A simulation stepped from Python: ``step()`` advances one physics step
    (``scenario.physics_step`` s), ``step(n)`` n steps with the GIL released; ``state()`` is the
    current row (dict, SI); with ``collect`` every row (from t = 0) is kept in Rust and read by
    ``trace()`` / ``traces()``."""

    def __init__(self, scenario: Scenario, collect: bool = True):
        self._s = _native.Simulation(scenario, collect)

    def step(self, n: int = 1) -> None:
        """Advances ``n`` physics steps."""
        if n == 1:
            self._s.step()
        else:
            self._s.step_n(n)

    @property
    def time(self) -> float:
        """Simulated time [s]."""
        return self._s.time

    @property
    def steps(self) -> int:
        """Physics steps taken."""
        return self._s.steps

    @property
    def channels(self) -> List[str]:
        """Channel names, the scenario's first."""
        return self._s.channels

    def gas_mass(self) -> float:
        """Total gas mass in the network [kg]."""
        return self._s.gas_mass()

    def state(self) -> Dict[str, float]:
        """The scenario channel's current row: column -> value (SI)."""
        return self._s.state()

    def trace(self, channel: Union[int, str] = 0) -> Trace:
        """The collected rows of a channel (index or name; 0: the scenario's)."""
        k = self.channels.index(channel) if isinstance(channel, str) else channel
        return Trace(self._s.trace(k))

    def traces(self) -> Dict[str, Trace]:
        """Every channel's collected rows, by name."""
        return {n: self.trace(k) for k, n in enumerate(self.channels)}


# ---- analysis -------------------------------------------------------------------------------


class Linearization:
    """The linear model about the equilibrium (``pneumatic-teleop linearize --json``):
    ``A``, ``B``, ``C``, ``D`` (numpy; ``Φ``, ``Γ`` when sampled), ``states``/``inputs``/
    ``outputs`` (lists of ``(name, unit)``), ``operating_point`` (state units), ``margins``
    (dict: phase_margin_deg, crossover_hz, gain_margin_db, phase_crossover_hz; None where
    undefined), and every other field of the JSON in ``data``."""

    def __init__(self, d: Mapping[str, Any]):
        self.data: Dict[str, Any] = _json.loads(d["json"])
        self.A: _np.ndarray = d["A"]
        self.B: _np.ndarray = d["B"]
        self.C: _np.ndarray = d["C"]
        self.D: _np.ndarray = d["D"]
        named = lambda k: [(s["name"], s["unit"]) for s in self.data[k]]  # noqa: E731
        self.states = named("states")
        self.inputs = named("inputs")
        self.outputs = named("outputs")
        self.operating_point = _np.array(self.data["operating_point"])
        self.margins: Dict[str, Optional[float]] = self.data["margins"]
        self.closed_loop_stable: bool = self.data["closed_loop_stable"]
        self.p_eq_pa: float = self.data["p_eq_pa"]

    def __getitem__(self, key: str) -> Any:
        return self.data[key]


def linearize(scenario: Scenario, timing: str = "sampled", progress: Progress = True) -> Linearization:
    """Linearises ``scenario``'s rig about its equilibrium; ``timing`` ``"sampled"`` (the
    controller at its period, zero-order hold: ``A`` is ``Φ``) or ``"continuous"``."""
    with _Bar(progress, "linearize") as bar:
        return Linearization(_native.linearize(scenario, timing, bar.callback()))


class StabilityMap:
    """The phase-margin map (paper Fig. 7): ``kp`` [V/Pa] (rows) × ``ks`` [N/m] (columns)
    arrays ``phase_margin_deg`` (NaN without a gain crossover), ``gain_margin_db`` (+inf
    without a phase crossover), ``crossover_hz``, ``closed_loop_stable`` (bool) and
    ``operating_point`` (the rig's K_p [V/Pa], K_s [N/m])."""

    def __init__(self, kp: _np.ndarray, ks: _np.ndarray, d: Mapping[str, Any]):
        self.kp, self.ks = kp, ks
        self.phase_margin_deg: _np.ndarray = d["phase_margin_deg"]
        self.gain_margin_db: _np.ndarray = d["gain_margin_db"]
        self.crossover_hz: _np.ndarray = d["crossover_hz"]
        self.closed_loop_stable: _np.ndarray = d["closed_loop_stable"]
        self.operating_point = tuple(d["operating_point"])

    def stable_margin(self) -> _np.ndarray:
        """The phase margin where the closed loop is stable, NaN elsewhere (what Fig. 7 draws)."""
        return _np.where(self.closed_loop_stable, self.phase_margin_deg, _np.nan)


def stability_map(
    scenario: Scenario,
    kp: Sequence[float],
    ks: Sequence[float],
    timing: str = "sampled",
    progress: Progress = True,
) -> StabilityMap:
    """The phase margin over the grid ``kp`` [V/Pa] × ``ks`` [N/m] (``pneumatic-teleop
    stability``, whose flags are in V/bar and N/mm: multiply by 1e-5 and 1e3)."""
    kp_a = _np.asarray(kp, dtype=float)
    ks_a = _np.asarray(ks, dtype=float)
    with _Bar(progress, "stability map") as bar:
        d = _native.stability_map(scenario, list(kp_a), list(ks_a), timing, bar.callback())
    return StabilityMap(kp_a, ks_a, d)


def calibrate(
    scenario: Scenario,
    fit: Optional[Sequence[str]] = None,
    targets: Optional[Union[Sequence[str], Mapping[str, float]]] = None,
    timing: str = "sampled",
    progress: Progress = True,
) -> Dict[str, Any]:
    """Levenberg–Marquardt fit of the dotted parameters ``fit`` (default: supply pressure and
    dead volume) to ``targets`` (``"METRIC=VALUE[@SIGMA]"`` strings or a dict metric -> value,
    in the metric's unit: N/mm, deg, dB, Hz, bar; default: the paper's 0.29 N/mm and 80 deg);
    returns the report (``pneumatic-teleop calibrate --json``) as a dict."""
    if isinstance(targets, Mapping):
        targets = [f"{k}={v!r}" for k, v in targets.items()]
    with _Bar(progress, "calibrate") as bar:
        text = _native.calibrate(
            scenario,
            None if fit is None else list(fit),
            None if targets is None else list(targets),
            timing,
            bar.callback(),
        )
    return _json.loads(text)


def suite(
    dir: PathLike = "assets/scenarios",
    out: PathLike = "out/suite",
    traces: bool = True,
    sweeps: bool = True,
    progress: Progress = True,
) -> Dict[str, Any]:
    """Runs every scenario of ``dir`` with the transparency metrics (and, with ``sweeps``, the
    felt-stiffness sweep and the Z-width analysis), writes ``out/suite.md`` with its figures
    (``pneumatic-teleop suite``) and returns the report as a dict."""
    with _Bar(progress, "suite") as bar:
        text = _native.suite(_os.fspath(dir), _os.fspath(out), traces, sweeps, bar.callback())
    return _json.loads(text)


def optimize(
    spec: PathLike,
    out: PathLike = "out/optimize",
    verify: bool = True,
    progress: Progress = True,
) -> str:
    """The design optimisation of the spec file ``spec`` (``pneumatic-teleop optimize SPEC --out
    OUT``, docs/optimization.md): NSGA-II over the spec's variables on the linear model, the
    sensitivity study and, with ``verify``, the best designs re-simulated on Rapier. Writes
    ``pareto.csv``, ``pareto.png``, ``sensitivity.csv``/``.png`` and ``report.md`` into ``out``
    and returns the report's markdown text. A bad spec raises :class:`OptimizeError` whose
    ``field`` is the spec key (``variable[0].name``, ``objective[1].metric``, …)."""
    with _Bar(progress, "optimize") as bar:
        return _native.optimize(_os.fspath(spec), _os.fspath(out), verify, bar.callback())


__all__ = [
    "TRACE_COLUMNS",
    "Rig",
    "Scenario",
    "Simulation",
    "Trace",
    "ChannelRun",
    "RunResult",
    "Linearization",
    "StabilityMap",
    "load_scenario",
    "scenario_from_str",
    "load_rig",
    "rig_from_str",
    "params",
    "run",
    "linearize",
    "stability_map",
    "calibrate",
    "suite",
    "optimize",
    "PneumaticTeleopError",
    "RigError",
    "RigIoError",
    "RigXmlError",
    "RigTooDeepError",
    "RigInvalidError",
    "RigCircuitError",
    "ScenarioError",
    "ScenarioIoError",
    "ScenarioTomlError",
    "ScenarioKeyError",
    "ScenarioCircuitError",
    "ScenarioReferenceError",
    "TraceError",
    "OutputError",
    "OptimizeError",
    "AnalysisError",
    "CalibrationError",
    "ReportError",
    "ParameterError",
]
