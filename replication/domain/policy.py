"""A trained actor as data: π(s) = max_action · tanh(MLP(s)), its layers' weights and biases in a NumPy
``.npz`` beside the run's log (``<algorithm>.policy.npz``, a few tens of KB at 64-64), loadable without
torch or the training code: :func:`load_policy` returns a :class:`SavedPolicy` with ``act(obs)`` and,
read from the run's manifest beside it, the task it was trained on: ``make_env()`` gives that task
(the run's environment config, reset with the run's seed, so that its target is the run's fixed one).

The file is written deterministically (the zip entries carry a fixed date), so that a retrained run
gives the same bytes. ``act`` evaluates the MLP in NumPy float32: the same function as the trained
actor, its last bits rounded as NumPy's products round them (tested against the actor: within 1e-6).
"""

from __future__ import annotations

import dataclasses
import io
import json
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from replication.domain.env.config import EnvConfig

if TYPE_CHECKING:
    from replication.domain.env.reach import ReachEnv

__all__ = ["POLICY_SUFFIX", "SavedPolicy", "load_policy", "policy_bytes", "run_task"]

POLICY_SUFFIX = ".policy.npz"
"""The suffix of a run's saved final actor, after ``<algorithm>``."""

_FIXED_DATE = (1980, 1, 1, 0, 0, 0)


@dataclass(frozen=True, eq=False)  # arrays: compare their fields with numpy
class SavedPolicy:
    """The greedy policy of a trained actor: ReLU layers, then tanh scaled to ±``max_action``."""

    weights: tuple[np.ndarray, ...]
    """Layer j's weight (fan_out, fan_in), input to output."""
    biases: tuple[np.ndarray, ...]
    """Layer j's bias (fan_out,)."""
    max_action: float
    env_config: EnvConfig | None = None
    """The task the actor was trained on (its run's manifest), if known."""
    seed: int | None = None
    """The run's seed (2021 + group): its first reset draws the run's target."""

    def make_env(self) -> ReachEnv:
        """The environment this policy was trained on: a :class:`~replication.domain.env.reach.ReachEnv` of
        the run's config, reset once with the run's seed, so that its target is the run's (with one
        fixed target per run, the default, later ``reset()`` calls keep it; pass no seed to them).
        ValueError if the policy was loaded without its run's manifest."""
        from replication.domain.env.reach import ReachEnv

        if self.env_config is None or self.seed is None:
            raise ValueError("this policy was loaded without its run's manifest: its task is unknown")
        env = ReachEnv(self.env_config)
        env.reset(seed=self.seed)
        return env

    def act(self, obs: Any) -> np.ndarray:
        """Actions (..., act_dim) for observations (..., obs_dim): no exploration noise."""
        x = np.asarray(obs, dtype=np.float32)
        for j, (weight, bias) in enumerate(zip(self.weights, self.biases, strict=True)):
            x = x @ weight.T + bias
            if j < len(self.weights) - 1:
                x = np.maximum(x, 0)
        return (self.max_action * np.tanh(x)).astype(np.float32)

    __call__ = act  # a policy as the evaluation episodes call it


def policy_bytes(layers: list[tuple[np.ndarray, np.ndarray]], max_action: float) -> bytes:
    """The ``.npz`` of an actor's ``layers`` ((weight, bias) input to output) and ``max_action``."""
    arrays: dict[str, np.ndarray] = {"max_action": np.asarray(max_action, dtype=np.float64)}
    for j, (weight, bias) in enumerate(layers):
        arrays[f"weight{j}"] = np.ascontiguousarray(weight, dtype=np.float32)
        arrays[f"bias{j}"] = np.ascontiguousarray(bias, dtype=np.float32).reshape(-1)
    buffer = io.BytesIO()
    with zipfile.ZipFile(buffer, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, array in arrays.items():
            entry = io.BytesIO()
            np.lib.format.write_array(entry, np.asarray(array), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=_FIXED_DATE)
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, entry.getvalue())
    return buffer.getvalue()


def run_task(manifest: dict[str, Any]) -> tuple[EnvConfig, int]:
    """The task of a run from its manifest: its environment config and its seed. A field the manifest
    lacks (added to :class:`~replication.domain.env.config.EnvConfig` after the run) takes its default, which is what
    the code did
    before (``replication.experiments.runs.ADDED_FIELDS``; tested)."""
    saved = manifest["config"]["env"]
    unknown = sorted(set(saved) - {f.name for f in dataclasses.fields(EnvConfig)})
    if unknown:
        raise ValueError(f"the run's task has fields this code does not know: {unknown} (newer code made it)")
    fields: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in saved.items()}
    return EnvConfig(**fields), int(manifest["seed"])


def load_policy(run: str | Path) -> SavedPolicy:
    """The saved final actor of ``run``: its ``.policy.npz``, or the run's files' stem
    (e.g. ``data/runs/quick/group1/td3``); ValueError naming the file if there is none. With the
    run's manifest beside it (``<algorithm>.manifest.json``), the policy knows its task
    (:meth:`SavedPolicy.make_env`)."""
    path = Path(run)
    if not path.name.endswith(POLICY_SUFFIX):
        path = path.with_name(path.name + POLICY_SUFFIX)
    if not path.is_file():
        raise ValueError(f"no saved policy at {path} (runs completed before policies were saved keep none)")
    manifest = path.with_name(path.name.removesuffix(POLICY_SUFFIX) + ".manifest.json")
    env_config, seed = run_task(json.loads(manifest.read_text())) if manifest.is_file() else (None, None)
    with np.load(path, allow_pickle=False) as data:
        depth = sum(1 for name in data.files if name.startswith("weight"))
        weights = tuple(data[f"weight{j}"] for j in range(depth))
        biases = tuple(data[f"bias{j}"] for j in range(depth))
        return SavedPolicy(weights, biases, float(data["max_action"]), env_config, seed)
