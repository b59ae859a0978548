"""Type stubs of the extension module ``skill_babbling._core``.

Shapes: R rollouts per episode, N action dimension, M outcome (task-space) dimension, K any
number of rows, P prototypes. Arrays are float64; float32, integer arrays and lists given as
arguments are converted.
"""

from os import PathLike
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union, overload

import numpy as np
import numpy.typing as npt

__version__: str

ArrayLike = npt.ArrayLike
F64 = npt.NDArray[np.float64]
Bools = npt.NDArray[np.bool_]
PlantFn = Callable[[F64], Union[ArrayLike, Tuple[ArrayLike, ArrayLike], Tuple[ArrayLike, ArrayLike, ArrayLike]]]
CriterionFn = Callable[[F64, F64, F64, F64], ArrayLike]
CriterionLike = Union["Softmax", "InRegion", "Feasible", "Direction", CriterionFn]

class Proposal:
    """One episode's proposal."""
    episode: int
    seed_index: int | None  # None: the strategy explores from no prototype
    seed: F64  # (M,)
    seed_action: F64  # (N,)
    targets: F64  # (R, M)
    actions: F64  # (R, N)

class EpisodeReport:
    """What one episode did."""
    episode: int
    seed_index: int | None  # None: the strategy explores from no prototype
    seed: F64  # (M,)
    targets: F64  # (R, M)
    actions: F64  # (R, N)
    outcomes: F64  # (R, M)
    feasible: List[bool]  # R
    weights: F64  # (R,)
    added: List[int]
    prototypes: int
    invalid: int
    learned: int
    elapsed: float  # seconds

class Feasible:
    def __init__(self) -> None: ...

class Direction:
    def __init__(self) -> None: ...

class InRegion:
    def __init__(
        self,
        inside: Optional[Callable[[F64], ArrayLike]] = None,
        *,
        lower: Optional[ArrayLike] = None,
        upper: Optional[ArrayLike] = None,
        name: str = "region",
    ) -> None: ...

class Softmax:
    def __init__(
        self, cost: Callable[[F64], ArrayLike], alpha: float = 1.0, norm: str = "max", name: str = "softmax"
    ) -> None: ...

class Babbler:
    def __init__(
        self,
        initial_action: ArrayLike,
        initial_outcome: ArrayLike,
        rollouts: int = 10,
        gamma: float = 0.1,
        sigma_act: Union[float, ArrayLike, None] = None,
        sigma_task: Optional[float] = None,
        bounds: Optional[Tuple[ArrayLike, ArrayLike]] = None,
        learner: Any = None,
        criteria: Sequence[CriterionLike] = (),
        seed: int = 1,
        parallel: bool = False,
        strategy: Union[str, Dict[str, Any], None] = None,
        outcome_bounds: Optional[Tuple[ArrayLike, ArrayLike]] = None,
        probes: int = 3,
    ) -> None: ...
    def ask(self) -> Proposal: ...
    def withdraw(self) -> bool: ...
    def cancel(self) -> bool: ...
    def tell(self, outcomes: ArrayLike, feasible: Optional[ArrayLike] = None) -> EpisodeReport: ...
    def step(self, plant: PlantFn) -> EpisodeReport: ...
    def run(
        self,
        plant: PlantFn,
        episodes: int = 1000,
        callback: Optional[Callable[[EpisodeReport], Optional[bool]]] = None,
        progress: Optional[bool] = None,
    ) -> int: ...
    def calibrate(self, plant: PlantFn) -> int: ...
    def predict(self, targets: ArrayLike) -> F64: ...
    def inside(self, targets: ArrayLike) -> Union[Bools, bool]: ...
    def expected_error(self, targets: ArrayLike) -> Union[F64, float]: ...  # (K,) or one, task units
    @property
    def prototypes(self) -> F64: ...  # (P, M)
    @property
    def episode(self) -> int: ...
    @property
    def since_growth(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    @property
    def outcome_dim(self) -> int: ...
    @property
    def rollouts(self) -> int: ...
    @property
    def gamma(self) -> float: ...
    @property
    def criteria(self) -> List[str]: ...
    @property
    def initial_action(self) -> F64: ...
    @property
    def initial_outcome(self) -> F64: ...
    @property
    def experiment(self) -> Optional[str]: ...
    @property
    def learner(self) -> str: ...
    @property
    def strategy(self) -> str: ...
    def save(self, path: Union[str, PathLike[str]]) -> PathLike[str]: ...
    def state_json(self) -> str: ...
    @staticmethod
    def _restore(origin: str, state: str, criteria: List[Any]) -> Babbler: ...

class Skill:
    def predict(self, targets: ArrayLike) -> F64: ...
    def inside(self, targets: ArrayLike) -> Union[Bools, bool]: ...
    def expected_error(self, targets: ArrayLike) -> Union[F64, float]: ...  # (K,) or one, task units
    @property
    def prototypes(self) -> F64: ...
    @property
    def experiment(self) -> Optional[str]: ...
    def query(self, target: ArrayLike) -> Dict[str, Any]: ...

class Plant:
    def __call__(self, actions: ArrayLike) -> F64: ...
    def rollout(self, actions: ArrayLike) -> Tuple[F64, Bools]: ...
    @property
    def action_dim(self) -> int: ...
    @property
    def outcome_dim(self) -> int: ...
    @property
    def bounds(self) -> Optional[Tuple[F64, F64]]: ...

class TestSet:
    name: str
    targets: F64  # (K, M)
    spacing: float
    margin: float

def tasks() -> List[Tuple[str, str]]: ...

class Experiment:
    def __init__(self, name: str, settings: Optional[Dict[str, Any]] = None) -> None: ...
    @property
    def name(self) -> str: ...
    @property
    def settings(self) -> Dict[str, Any]: ...
    @property
    def plant(self) -> Plant: ...
    @property
    def initial_action(self) -> F64: ...
    @property
    def action_dim(self) -> int: ...
    @property
    def outcome_dim(self) -> int: ...
    @property
    def test_sets(self) -> List[TestSet]: ...
    def babbler(self, seed: Optional[int] = None) -> Babbler: ...
    def evaluate(self, babbler: Babbler) -> Dict[str, Dict[str, float]]: ...
    def evaluation(self, babbler: Babbler) -> Dict[str, Any]: ...

class Dmp:
    @staticmethod
    def fit(
        demo: ArrayLike,
        tau: float = 1.0,
        kappa: float = 0.1,
        delta: Optional[float] = None,
        basis: int = 10,
        width: Optional[float] = None,
    ) -> Dmp: ...
    @property
    def dim(self) -> int: ...
    @property
    def demo_len(self) -> int: ...
    @property
    def weights(self) -> F64: ...  # (D, G)
    @property
    def start(self) -> F64: ...
    @property
    def goal(self) -> F64: ...
    def parameters(self, with_goal: bool = False) -> F64: ...
    def rollout(self, weights: Optional[ArrayLike] = None, steps: Optional[int] = None, with_goal: bool = False) -> F64: ...

class BinPicking:
    """The paper's bin-picking task: MJCF, the library's collision verdicts, FK, DMP motions.
    Postures q: (K, 7) rad (or (7,)); lengths in m."""
    def __init__(self) -> None: ...
    def mjcf(self) -> str: ...
    @property
    def dof(self) -> int: ...
    @property
    def joint_limits(self) -> F64: ...  # (7, 2) rad
    @property
    def steps(self) -> int: ...
    @property
    def action_dim(self) -> int: ...
    @property
    def bounds(self) -> Optional[Tuple[F64, F64]]: ...
    @property
    def initial_action(self) -> F64: ...  # (N,)
    def collides(self, q: ArrayLike) -> Any: ...  # (K,) bool, or bool
    def clearance(self, q: ArrayLike) -> Any: ...  # (K,) m, or float
    def within_limits(self, q: ArrayLike) -> Any: ...  # (K,) bool, or bool
    def frames(self, q: ArrayLike) -> F64: ...  # (K, 9, 3) m, or (9, 3)
    def tool_point(self, q: ArrayLike) -> F64: ...  # (K, 3) m, or (3,)
    def motion(self, actions: ArrayLike, clip: bool = True) -> F64: ...  # (R, S, 7) rad, or (S, 7)

def load(path: Union[str, PathLike[str]]) -> Skill: ...
def run_folder(
    babbler: Babbler,
    plant: Callable[[F64], Any],
    out: Union[str, PathLike[str]],
    test_sets: Dict[str, F64],
    episodes: int = 1000,
    eval_every: int = 100,
    name: str = "custom",
    task: Optional[Dict[str, Any]] = None,
    resume: bool = False,
    force: bool = False,
    progress: Optional[bool] = None,
    patience: Optional[int] = None,
    idle_limit: int = 200,
    checkpoint_every: int = 100,
    checkpoint_seconds: float = 5.0,
    plateau: Optional[int] = None,
    keep_best: bool = False,
) -> Dict[str, Any]: ...
def run_experiment(
    name: str,
    seed: Optional[int] = None,
    episodes: Optional[int] = None,
    out: Optional[str] = None,
    resume: bool = False,
    force: bool = False,
    settings: Optional[Dict[str, Any]] = None,
) -> Dict[str, Any]: ...

# Studies as plans of runs (used by skill_babbling.ray); plans are JSON text.
Path = Union[str, PathLike[str]]

class FolderLock:
    def release(self) -> None: ...

def plan_trials(
    name: str,
    trials: int,
    out: Path,
    seed: Optional[int] = None,
    episodes: Optional[int] = None,
    learner: Optional[str] = None,
    settings: Optional[Dict[str, Any]] = None,
    config: Optional[Path] = None,
) -> str: ...
def plan_scaling(
    dofs: Sequence[int],
    learners: Sequence[str],
    trials: int,
    out: Path,
    seed: Optional[int] = None,
    episodes: Optional[int] = None,
    settings: Optional[Dict[str, Any]] = None,
    config: Optional[Path] = None,
) -> str: ...
def run_planned(run: str, out: Path, resume: bool = False, force: bool = False) -> Dict[str, Any]: ...
def prepare_trials(plan: str, force: bool = False) -> FolderLock: ...
def claim_folder(out: Path, force: bool = False) -> FolderLock: ...
def store_run(dir: Path, files: Dict[str, bytes], force: bool = False) -> None: ...
def finish_trials(plan: str) -> Dict[str, Any]: ...
def finish_scaling(plan: str) -> Dict[str, Any]: ...

# The benchmark of exploration strategies.
def benchmark(
    out: Path,
    quick: bool = False,
    budget: Optional[int] = None,
    trials: Optional[int] = None,
    seed: Optional[int] = None,
    strategies: Optional[Sequence[str]] = None,
    learners: Optional[Sequence[str]] = None,
    tasks: Optional[Sequence[str]] = None,
    settings: Optional[Dict[str, Any]] = None,
    jobs: Optional[int] = None,
    resume: bool = False,
    force: bool = False,
) -> Dict[str, Any]: ...
def plan_benchmark(
    out: Path,
    quick: bool = False,
    budget: Optional[int] = None,
    trials: Optional[int] = None,
    seed: Optional[int] = None,
    strategies: Optional[Sequence[str]] = None,
    learners: Optional[Sequence[str]] = None,
    tasks: Optional[Sequence[str]] = None,
    settings: Optional[Dict[str, Any]] = None,
) -> str: ...
def finish_benchmark(plan: str) -> Dict[str, Any]: ...
