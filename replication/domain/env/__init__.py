"""The paper's reaching task: configuration, pure equations, the gymnasium environment and its vectorised form.

``gymnasium.make("replication/Reach-v0")`` and ``gymnasium.make_vec("replication/Reach-v0", num_envs=N)``
build them once this package is imported.
"""

import gymnasium

from replication.domain.env.config import EnvConfig
from replication.domain.env.reach import ReachEnv
from replication.domain.env.vector import VectorReachEnv

__all__ = ["ENV_ID", "EnvConfig", "ReachEnv", "VectorReachEnv"]

ENV_ID = "replication/Reach-v0"

if ENV_ID not in gymnasium.registry:
    gymnasium.register(
        id=ENV_ID,
        entry_point="replication.domain.env.reach:ReachEnv",
        vector_entry_point="replication.domain.env.vector:VectorReachEnv",
        disable_env_checker=False,
    )
