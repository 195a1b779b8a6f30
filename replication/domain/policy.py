"""A trained actor as data: π(s) = max_action · tanh(MLP(s)), its layers' weights and biases in a NumPy
``.npz`` beside the run's log (``<algorithm>.policy.npz``, a few tens of KB at 64-64), loadable without
torch or the training code: :func:`load_policy` returns a :class:`SavedPolicy` with ``act(obs)``.

The file is written deterministically (the zip entries carry a fixed date), so that a retrained run
gives the same bytes. ``act`` evaluates the MLP in NumPy float32: the same function as the trained
actor, its last bits rounded as NumPy's products round them (tested against the actor: within 1e-6).
"""

from __future__ import annotations

import io
import zipfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

__all__ = ["POLICY_SUFFIX", "SavedPolicy", "load_policy", "policy_bytes"]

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


def load_policy(run: str | Path) -> SavedPolicy:
    """The saved final actor of ``run``: its ``.policy.npz``, or the run's files' stem
    (e.g. ``data/runs/quick/group1/td3``); ValueError naming the file if there is none."""
    path = Path(run)
    if not path.name.endswith(POLICY_SUFFIX):
        path = path.with_name(path.name + POLICY_SUFFIX)
    if not path.is_file():
        raise ValueError(f"no saved policy at {path} (runs completed before policies were saved keep none)")
    with np.load(path, allow_pickle=False) as data:
        depth = sum(1 for name in data.files if name.startswith("weight"))
        weights = tuple(data[f"weight{j}"] for j in range(depth))
        biases = tuple(data[f"bias{j}"] for j in range(depth))
        return SavedPolicy(weights, biases, float(data["max_action"]))
