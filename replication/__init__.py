"""Replication of ATRTD3 (Hou et al., Actuators 2021, 10(10), 254).

``replication.load_policy(run)``: a completed run's final actor, with ``act(obs)``, without torch."""

from importlib import metadata

from replication.domain.policy import load_policy

__all__ = ["__version__", "load_policy"]

try:
    __version__ = metadata.version("atrtd3-replication")
except metadata.PackageNotFoundError:  # a checkout that is not installed
    __version__ = "unknown"
