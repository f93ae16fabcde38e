# Type stubs for the dcoupling package (points as rows; float64 arrays).
import os
from typing import Any, Literal, Mapping, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

ArrayLike = npt.ArrayLike
FloatArray = npt.NDArray[np.float64]
Pairs = Union[Literal["all", "reference"], Mapping[str, int], Sequence[Tuple[int, int]]]
Range = Tuple[float, float, float]

__version__: str
SURVEY_SOLVERS: Tuple[str, ...]
# Checked against FORMATION_LAWS by tests/python/test_scenario.py.
FormationLaw = Literal["distance-coupled", "gradient"]
FORMATION_LAWS: Tuple[FormationLaw, ...]
# Checked against AGENT_BODIES by tests/python/test_scenario.py.
AgentBody = Literal["single-integrator", "double-integrator", "unicycle"]
AGENT_BODIES: Tuple[AgentBody, ...]

class InputError(ValueError):
    file: str
    line: int
    column: int
    key: str
    message: str

class Estimator:
    def __init__(self, anchors: ArrayLike, pairs: Pairs = "all", max_condition_number: float = 1e12) -> None: ...
    def estimate(self, distances: ArrayLike) -> FloatArray: ...
    @property
    def weights(self) -> FloatArray: ...
    @property
    def offset(self) -> FloatArray: ...
    @property
    def condition_number(self) -> float: ...
    @property
    def anchors(self) -> FloatArray: ...
    @property
    def dimension(self) -> int: ...
    @property
    def anchor_count(self) -> int: ...
    @property
    def pairs(self) -> Pairs: ...
    @property
    def pair_list(self) -> list[Tuple[int, int]]: ...
    def matrix_A(self) -> FloatArray: ...
    def vector_b(self) -> FloatArray: ...
    def matrix_K(self) -> FloatArray: ...

class Live:
    """The controller of `dcoupling live` in process (one agent's epoch in, its command out)."""
    def __init__(self, scenario: Scenario, track: bool = False, range_sigma: float | None = None) -> None: ...
    def step(self, agent: int, t: float, ranges: ArrayLike) -> dict[str, Any]: ...
    def zero(self, agent: int, t: float, status: Literal["stale", "stopped"] = "stopped") -> dict[str, Any]: ...
    def target(self, agent: int, t: float) -> FloatArray: ...
    @property
    def dimension(self) -> int: ...
    @property
    def agent_count(self) -> int: ...
    @property
    def anchor_count(self) -> int: ...
    @property
    def ranges_per_epoch(self) -> int: ...

class Scenario:
    @property
    def task(self) -> Literal["homing", "formation"]: ...
    @property
    def source(self) -> str: ...
    @property
    def seed(self) -> int: ...
    @property
    def dimension(self) -> int: ...
    @property
    def agent_count(self) -> int: ...
    @property
    def simulation(self) -> dict[str, Any]: ...
    @property
    def noise(self) -> dict[str, Any]: ...
    @property
    def agent_model(self) -> dict[str, Any]: ...
    @property
    def controller(self) -> dict[str, Any]: ...
    @property
    def pairs(self) -> Pairs | None: ...
    @property
    def gain(self) -> FloatArray | float | None: ...
    @property
    def anchors(self) -> FloatArray | None: ...
    @property
    def true_anchors(self) -> FloatArray | None: ...
    @property
    def anchor_error(self) -> dict[str, FloatArray] | None: ...
    @property
    def starts(self) -> FloatArray | None: ...
    @property
    def targets(self) -> FloatArray | None: ...
    @property
    def formation(self) -> FloatArray | None: ...
    @property
    def law(self) -> FormationLaw | None: ...
    @property
    def edges(self) -> Literal["complete"] | list[Tuple[int, int]] | None: ...
    @property
    def start(self) -> dict[str, Any] | None: ...
    @property
    def start_positions(self) -> FloatArray | None: ...

class Result:
    t: FloatArray | None
    positions: FloatArray | None
    estimates: FloatArray | None
    metric: FloatArray | None
    metric_name: Literal["V", "W"]
    recorded: npt.NDArray[np.bool_] | None
    status: Literal["converged", "max_time", "diverged"]
    steps: int
    time: float
    # With a `safety:` block: min_distance, collisions, boundary_exits, infeasible_steps,
    # active_fraction, deadlocked, radius, margin (summary.json's safety record); else None.
    safety: dict[str, Any] | None
    @property
    def summary(self) -> dict[str, Any]: ...

def kabsch(points: ArrayLike, reference: ArrayLike) -> Tuple[FloatArray, FloatArray, float]: ...
def load_scenario(path: Union[str, os.PathLike[str]]) -> Scenario: ...
def scenario_from_dict(mapping: Mapping[str, Any], name: str = "<dict>") -> Scenario: ...
def simulate(scenario: Scenario, seed: int | None = None, record: bool = True) -> Result: ...
def predict(scenario: Scenario) -> dict[str, Any]: ...
def sweep(
    scenario: Scenario,
    rotations: Range | None = None,
    perturbations: Range | None = None,
    trials: int = 100,
    threads: int | None = None,
    seed: int | None = None,
    vary: dict[str, Range] | None = None,
) -> dict[str, npt.NDArray[Any]]: ...
Columns = dict[str, npt.NDArray[Any]]

def locate(
    anchors: Any,
    ranges: Any,
    height: float | None = None,
    bias: Any = None,
    dimension: Literal[2, 3] | None = None,
    refine: bool = False,
    weights: Any = None,
    epochs: str | None = None,
    time: str | None = None,
    min_flatness: float = 0.05,
    skip_bad: bool = False,
    robust: bool = True,
    robust_threshold: float = 0.5,
    range_sigma: float | None = None,
    track: bool = False,
    smooth: bool = False,
    process_noise: float = 0.5,
    gate: float = 3.0,
    inject_nlos: float | None = None,
    nlos_seed: int | None = None,
    nlos_extra: Tuple[float, float] | None = None,
    smooth_covariance: Literal["filtered", "rts"] | None = None,
    pattern_min_speed: float = 0.1,
    pattern_below: Literal["hold", "off"] = "hold",
    pattern_jacobian: bool = True,
    times: str | None = None,  # deprecated spelling of time
    tdoa: bool = False,
    rigid_body: Any = None,
    smooth_lag: float | None = None,
) -> Tuple[Columns, dict[str, Any]]: ...
def calibrate(
    anchors: Any,
    ranges: Any,
    height: float | None = None,
    dimension: Literal[2, 3] | None = None,
    epochs: str | None = None,
    time: str | None = None,
    skip_bad: bool = False,
    pattern: Literal["heading"] | None = None,
    pattern_harmonics: int | Tuple[int, int] = 2,
    pattern_min_speed: float = 0.1,
    times: str | None = None,  # deprecated spelling of time
) -> Tuple[Columns, dict[str, Any]]: ...
def survey(
    ranges: Any,
    dimension: Literal[2, 3] = 2,
    anchor_height: float | None = None,
    tag_height: float | None = None,
    prior: Any = None,
    anchor_ranges: Any = None,
    loss: Literal["huber", "cauchy"] = "huber",
    loss_scale: float = 0.1,
    epochs: str | None = None,
    time: str | None = None,
    skip_bad: bool = False,
    times: str | None = None,  # deprecated spelling of time
    solver: Literal["schur", "ceres"] = "schur",
) -> Tuple[Columns, Columns, dict[str, Any]]: ...
