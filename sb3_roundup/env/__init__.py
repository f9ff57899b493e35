"""The roundup environment: batched simulator, PettingZoo view and SB3 vectorised views."""

from sb3_roundup.env.config import SCENARIOS, RoundupConfig, make_config
from sb3_roundup.env.core import RoundupCore
from sb3_roundup.env.observation import ObservationLayout
from sb3_roundup.env.parallel_env import RoundupParallelEnv, parallel_env
from sb3_roundup.env.vec_env import RoundupVecEnv, make_vec_env

__all__ = [
    "SCENARIOS",
    "ObservationLayout",
    "RoundupConfig",
    "RoundupCore",
    "RoundupParallelEnv",
    "RoundupVecEnv",
    "make_config",
    "make_vec_env",
    "parallel_env",
]
