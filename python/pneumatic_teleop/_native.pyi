"""Type stubs of the PyO3 extension ``pneumatic_teleop._native`` (python/src/). SI units
throughout, pressures absolute; gains K_p in V/Pa, K_s in N/m. Use the package's functions
(``pneumatic_teleop.run``, ``linearize``, …), which parse the JSON texts returned here."""

from typing import Any, Callable, Dict, List, Optional, Tuple

import numpy as np
import numpy.typing as npt

TRACE_COLUMNS: List[str]

Callback = Optional[Callable[[float], Any]]

class PneumaticTeleopError(Exception):
    """Base of every error; the Rust error's fields as attributes (None where it has none)."""

    file: Optional[str]
    element: Optional[str]
    field: Optional[str]
    line: Optional[int]
    column: Optional[int]
    message: Optional[str]

class RigError(PneumaticTeleopError): ...
class RigIoError(RigError): ...
class RigXmlError(RigError):
    """``line``, ``column``: 1-based position of the XML error."""

class RigTooDeepError(RigError):
    """``element``: the tag beyond the nesting limit; ``limit`` (as text): the limit."""

    limit: str

class RigInvalidError(RigError):
    """``element``: the element kind (joint, link, valve, …); ``name``: its name attribute;
    ``attribute`` (= ``field``): the attribute or sub-element at fault."""

    name: str
    attribute: str

class RigCircuitError(RigError): ...
class ScenarioError(PneumaticTeleopError): ...
class ScenarioIoError(ScenarioError): ...
class ScenarioTomlError(ScenarioError):
    """``line``, ``column``: where the TOML parser put the error (None if it did not say)."""

class ScenarioKeyError(ScenarioError):
    """``key`` (= ``field`` = ``element``): the dotted key at fault."""

    key: str

class ScenarioCircuitError(ScenarioError):
    """``key``: ``"parameters"``; the message names the parameter and its bound."""

    key: str

class ScenarioReferenceError(ScenarioError): ...
class TraceError(ScenarioError): ...
class OutputError(PneumaticTeleopError):
    """``path`` (= ``file``): the file or folder; ``op``: what was being done."""

    path: str
    op: str

class AnalysisError(PneumaticTeleopError): ...
class CalibrationError(PneumaticTeleopError): ...
class ReportError(PneumaticTeleopError): ...
class ParameterError(PneumaticTeleopError):
    """``field``: the dotted name or argument refused."""

class OptimizeError(PneumaticTeleopError):
    """``file``: the spec; ``field``: the spec key refused (``variable[0].name``, …)."""

class Scenario:
    """A loaded and checked scenario (configuration, rig, resolved parameters)."""

    @staticmethod
    def load(path: str) -> "Scenario":
        """A scenario file (TOML) or a rig (``.urdf``) in the CLI's minimal scenario."""
    @staticmethod
    def from_str(text: str, file: str = "<string>", base: str = ".") -> "Scenario":
        """Scenario TOML text; ``file`` labels errors, ``base`` resolves a relative rig path."""
    @staticmethod
    def default_wall() -> "Scenario":
        """The embedded default scenario (5 m rig, slave pushed against a wall)."""
    @property
    def file(self) -> str:
        """File label used in errors and summaries."""
    @property
    def physics_step(self) -> float:
        """Physics step [s]."""
    @property
    def duration(self) -> float:
        """Scheduled duration [s]."""
    @property
    def channels(self) -> List[str]:
        """The rig's channel names, in rig order."""
    def copy(self) -> "Scenario":
        """An independent copy."""
    def set_parameter(self, name: str, value: float) -> int:
        """Sets every parameter matching the dotted ``name`` (``*`` = one segment) to ``value``
        [SI]; returns how many. ParameterError if none, ScenarioCircuitError if a bound breaks
        (the scenario is then unchanged)."""
    def params_json(self) -> str:
        """Every resolved parameter, JSON (``pneumatic-teleop params --json``)."""

class Rig:
    """A rig description (URDF with ``<pneumatic_circuit>``), loaded and checked."""

    @staticmethod
    def load(path: str) -> "Rig": ...
    @staticmethod
    def from_str(text: str, file: str = "<string>") -> "Rig": ...
    @property
    def file(self) -> str: ...
    @property
    def robot_name(self) -> str: ...
    @property
    def channels(self) -> List[str]: ...
    @property
    def joints(self) -> List[str]: ...
    def scenario(self) -> Scenario:
        """The rig (loaded from a file) in the CLI's minimal scenario."""

class Simulation:
    """A running simulation; with ``collect`` every row of every channel is kept in Rust."""

    def __init__(self, scenario: Scenario, collect: bool = True) -> None: ...
    def step(self) -> None:
        """One physics step."""
    def step_n(self, n: int) -> None:
        """``n`` physics steps, GIL released."""
    @property
    def time(self) -> float:
        """Simulated time [s]."""
    @property
    def steps(self) -> int: ...
    @property
    def channels(self) -> List[str]: ...
    def gas_mass(self) -> float:
        """Total gas mass [kg]."""
    def state(self) -> Dict[str, float]:
        """The scenario channel's current row (TRACE_COLUMNS -> SI value)."""
    def trace(self, k: int = 0) -> npt.NDArray[np.float64]:
        """Channel ``k``'s collected rows, shape (n, 19)."""

def run(scenario: Scenario, progress: Callback = None) -> Dict[str, Any]:
    """``summary`` (JSON text), ``channels`` (list of dicts: name, master_axis, slave_axis,
    trace (n, 19), summary JSON), and for multi-axis rigs ``felt``, ``contact`` (n, 3) [N] and
    ``e_vector`` (n,) [-]."""

def linearize(scenario: Scenario, timing: str = "sampled", progress: Callback = None) -> Dict[str, Any]:
    """``json`` (``linearize --json``'s text) and ``A``, ``B``, ``C``, ``D`` arrays."""

def stability_map(
    scenario: Scenario,
    kp: List[float],
    ks: List[float],
    timing: str = "sampled",
    progress: Callback = None,
) -> Dict[str, Any]:
    """(len(kp), len(ks)) arrays ``phase_margin_deg`` [deg], ``gain_margin_db`` [dB],
    ``crossover_hz`` [Hz], ``closed_loop_stable`` (bool), and ``operating_point``
    (K_p [V/Pa], K_s [N/m]). ``kp`` in V/Pa, ``ks`` in N/m."""

def calibrate(
    scenario: Scenario,
    fit: Optional[List[str]] = None,
    targets: Optional[List[str]] = None,
    timing: str = "sampled",
    progress: Callback = None,
) -> str:
    """The calibration report's JSON text (``calibrate --json``)."""

def suite(
    dir: str, out: str, traces: bool = True, sweeps: bool = True, progress: Callback = None
) -> str:
    """Runs the suite into ``out``; the report's JSON text."""

def optimize(spec: str, out: str, verify: bool = True, progress: Callback = None) -> str:
    """Runs the optimisation of the spec file into ``out``; the report's markdown text."""

