"""Type stubs of imitate's native module (crates/imitate-python)."""

from os import PathLike
from pathlib import Path
from typing import Any, Callable, Optional, Sequence, Tuple, TypedDict, Union

import numpy as np
import numpy.typing as npt

__version__: str

#: An environment: a native id, any Gymnasium id, a ``gymnasium.Env``, a function returning
#: one, or a Gymnasium vector environment (its ``env_fns``).
EnvLike = Union[str, Any, Callable[[], Any]]
PathArg = Union[str, "PathLike[str]"]
Progress = Union[bool, Callable[[int, int, Optional[float]], Any], None]

class EvalResult(TypedDict):
    returns: npt.NDArray[np.float64]
    lengths: npt.NDArray[np.int64]
    mean_return: float
    std_return: float
    mean_length: float
    env_id: str
    seed: int

class Demonstrations:
    """Expert demonstrations: transitions stored episode after episode (the ``.npz`` format)."""

    @staticmethod
    def load(path: PathArg) -> "Demonstrations": ...
    @staticmethod
    def from_arrays(
        env: EnvLike,
        obs: npt.ArrayLike,
        actions: npt.ArrayLike,
        rewards: npt.ArrayLike,
        next_obs: npt.ArrayLike,
        terminated: npt.ArrayLike,
        truncated: npt.ArrayLike,
    ) -> "Demonstrations": ...
    @staticmethod
    def from_imitation(
        path: PathArg,
        env: str,
        discrete_actions: Optional[int] = None,
        allow_missing_rewards: bool = False,
    ) -> "Demonstrations": ...
    @staticmethod
    def from_minari(
        path: PathArg, env: Optional[str] = None, allow_missing_rewards: bool = False
    ) -> "Demonstrations": ...
    def to_minari(self, path: PathArg, dataset_id: Optional[str] = None, force: bool = False) -> str: ...
    def save(self, path: PathArg) -> None: ...
    @property
    def env_id(self) -> str: ...
    @property
    def expert_return(self) -> float: ...
    @property
    def n_episodes(self) -> int: ...
    @property
    def obs(self) -> npt.NDArray[np.float32]: ...
    @property
    def next_obs(self) -> npt.NDArray[np.float32]: ...
    @property
    def actions(self) -> Union[npt.NDArray[np.int64], npt.NDArray[np.float32]]: ...
    @property
    def rewards(self) -> npt.NDArray[np.float32]: ...
    @property
    def terminated(self) -> npt.NDArray[np.bool_]: ...
    @property
    def truncated(self) -> npt.NDArray[np.bool_]: ...
    @property
    def episode_returns(self) -> npt.NDArray[np.float64]: ...
    @property
    def episode_lengths(self) -> npt.NDArray[np.int64]: ...
    def __len__(self) -> int: ...

class Policy:
    """A trained policy, loaded from its directory (``policy.json``, ``policy.safetensors``)."""

    @staticmethod
    def load(path: PathArg, seed: int = 0) -> "Policy": ...
    def predict(
        self,
        observation: npt.ArrayLike,
        state: Any = None,
        episode_start: Any = None,
        deterministic: bool = True,
    ) -> Tuple[np.ndarray, None]: ...
    @property
    def env_id(self) -> str: ...
    @property
    def algo(self) -> str: ...
    @property
    def path(self) -> Path: ...
    @property
    def obs_dim(self) -> int: ...
    @property
    def eval_return(self) -> Optional[float]: ...
    @property
    def meta(self) -> dict: ...

def train(
    algo: str,
    env: EnvLike,
    demos: Union[Demonstrations, PathArg, None] = None,
    *,
    steps: Optional[int] = None,
    seed: Optional[int] = None,
    config: Optional[dict] = None,
    out: Optional[PathArg] = None,
    expert: Union[Policy, PathArg, None] = None,
    eval_episodes: Optional[int] = None,
    resume: bool = False,
    force: bool = False,
    progress: Progress = None,
    disc_preset: Optional[str] = None,
) -> Policy: ...
def record_demos(
    policy: Union[Policy, PathArg],
    env: Optional[EnvLike] = None,
    episodes: int = 50,
    seed: int = 0,
    deterministic: bool = True,
    out: Optional[PathArg] = None,
) -> Demonstrations: ...
def evaluate(
    policy: Union[Policy, PathArg],
    env: Optional[EnvLike] = None,
    episodes: int = 10,
    seed: int = 0,
    deterministic: bool = True,
) -> EvalResult: ...
def native_env_ids() -> Sequence[str]: ...
