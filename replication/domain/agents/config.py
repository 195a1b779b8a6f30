"""Every hyperparameter of the four algorithms, in one frozen, documented dataclass.

Defaults are the TD3 authors' current reference values (Fujimoto et al., github.com/sfujim/TD3)
where the paper gives none; "Paper" marks what the ATRTD3 paper fixes, "Interpretation" what we chose.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import asdict, dataclass
from typing import Any

__all__ = ["REBIRTH_VARIANTS", "TETANIC_SELECTIONS", "AgentConfig"]

REBIRTH_VARIANTS = ("copy_online", "reinitialize")
TETANIC_SELECTIONS = ("top_delta", "random")


@dataclass(frozen=True)
class AgentConfig:
    """Hyperparameters of DDPG, TD3, RTD3 and ATRTD3 (each algorithm reads the fields it uses)."""

    hidden_sizes: tuple[int, ...] = (256, 256)
    """Hidden layer widths of actor and critics (ReLU). TD3 reference."""
    actor_lr: float = 3e-4
    """Adam learning rate of the actor. TD3 reference."""
    critic_lr: float = 3e-4
    """Adam learning rate of the critics. TD3 reference."""
    batch_size: int = 256
    """Mini-batch size N (Alg. A1 l. 13). TD3 reference."""
    gamma: float = 0.99
    """Discount factor. TD3 reference."""
    tau: float = 0.005
    """Soft target update rate τ (Alg. A1 l. 29–30). TD3 reference."""
    policy_delay: int = 2
    """d of Alg. A1 l. 24: actor and target updates every d critic updates (DDPG: 1). TD3 reference."""
    exploration_noise: float = 0.1
    """σ of the Gaussian exploration noise, as a fraction of the largest action (Alg. A1 l. 7). TD3 reference."""
    target_noise: float = 0.2
    """σ̃ of the target-policy smoothing noise, fraction of the largest action (l. 14; DDPG: none). TD3 reference."""
    noise_clip: float = 0.5
    """c of l. 14: the smoothing noise is clipped to ±c, fraction of the largest action. TD3 reference."""
    normalize_critic_actions: bool = False
    """The critics see the actions divided by the largest action (in [−1, 1]), as Stable-Baselines3's
    TD3 does (it works in a [−1, 1]-scaled action space); False: in the task's units (±0.5 rad/s² here),
    as the TD3 reference feeds them (its tasks' largest action is mostly 1). Ours."""
    hand_written_backward: bool = True
    """Compute the update's gradients with the hand-written backward (``backprop.py``: autograd's
    products and reductions, about 14% faster on the quick grid) instead of autograd on the losses as
    ``core.py`` writes them. Bitwise autograd's on the CPU that made the committed runs; on another
    (seen: AMD EPYC, AVX2) a gradient may differ by a float32 rounding, which training amplifies, so
    it is part of a run's identity (committed runs used it). Ours."""
    warmup_steps: int = 2000
    """Environment steps of uniform random actions before the policy acts and learning starts.
    Interpretation: the TD3 reference uses 25,000 for million-step runs; 2,000 (100 episodes of the
    reaching task) suits runs of a few thousand episodes."""
    buffer_size: int = 1_000_000
    """Replay buffer capacity (transitions). TD3 reference."""
    reward_rewrite: bool = True
    """Train on the rewritten reward: add λ5·R_joint_vel to an episode's transitions when it stops
    (Alg. A1 l. 8–10), for every algorithm, the rewrite being part of the task. Off, the agent learns
    from λ4·r_step alone; the logged average score still uses the task's reward (Eq. 8). Interpretation."""
    rebirth_threshold: float = 0.2
    """Mini_utilization of Alg. A1 l. 17/20: a target critic whose Q-value utilization ratio (its share
    of minima in the clipped double-Q target) averages below this is reborn (RTD3, ATRTD3). Interpretation."""
    rebirth_window: int = 1000
    """K: critic updates over which the utilization ratio is averaged; after a rebirth the statistics
    reset, so K updates pass before the next one can trigger. Interpretation."""
    rebirth_variant: str = "copy_online"
    """How a target critic is reborn: "copy_online" (θ'_i ← θ_i) or "reinitialize" (critic i and its
    target drawn afresh). Interpretation (the RTD3 paper's rule could not be obtained)."""
    plastic_layers: tuple[str, ...] = ("fc1",)
    """Actor layers that amnesia and tetanic stimulation act on ("Actor.fc.weight" in Alg. 1–2):
    names among fc1 … fc{len(hidden_sizes) + 1}. Interpretation: the first hidden layer."""
    tetanic_top_t: int = 32
    """T of Alg. 1: number of most-strengthened weights considered for stimulation. Interpretation."""
    tetanic_kappa: float = 0.5
    """κ of Alg. 1: probability that each of the T weights is stimulated. Interpretation."""
    tetanic_selection: str = "top_delta"
    """Which T weights Alg. 1 considers: "top_delta" (the paper: the most strengthened by the update)
    or "random" (a sham control of ours: T entries drawn uniformly, the same number and size of
    perturbations without the selection)."""
    amnesia_threshold: float = 0.001
    """τ of Alg. 2: probability per environment step (after warm-up) that a neuron (weight row) is
    weakened. Interpretation."""
    amnesia_k: float = 0.01
    """k of Alg. 2 (mutation coefficient): a weakened row is scaled by 1 − k·U(0, 1). Interpretation."""

    def __post_init__(self) -> None:
        try:
            sizes = tuple(int(h) for h in self.hidden_sizes)
        except (TypeError, ValueError):
            raise ValueError(f"hidden_sizes must be positive integers, got {self.hidden_sizes!r}") from None
        if not sizes or any(h < 1 for h in sizes):
            raise ValueError(f"hidden_sizes must be one or more positive integers, got {self.hidden_sizes!r}")
        object.__setattr__(self, "hidden_sizes", sizes)
        object.__setattr__(self, "plastic_layers", tuple(self.plastic_layers))
        for name in ("actor_lr", "critic_lr"):
            _check(name, getattr(self, name), lambda v: v > 0, "a positive number")
        for name in ("batch_size", "policy_delay", "buffer_size", "rebirth_window"):
            _check(
                name, getattr(self, name), lambda v: isinstance(v, int) and v >= 1, "a positive integer", numeric=False
            )
        for name in ("warmup_steps", "tetanic_top_t"):
            _check(
                name,
                getattr(self, name),
                lambda v: isinstance(v, int) and v >= 0,
                "a non-negative integer",
                numeric=False,
            )
        for name in ("gamma", "tau", "tetanic_kappa", "amnesia_threshold", "amnesia_k", "rebirth_threshold"):
            _check(name, getattr(self, name), lambda v: 0 <= v <= 1, "a probability or fraction in [0, 1]")
        for name in ("exploration_noise", "target_noise", "noise_clip"):
            _check(name, getattr(self, name), lambda v: v >= 0, "a non-negative number")
        if self.tetanic_selection not in TETANIC_SELECTIONS:
            raise ValueError(
                f"tetanic_selection must be one of {list(TETANIC_SELECTIONS)}, got {self.tetanic_selection!r}"
            )
        if self.rebirth_variant not in REBIRTH_VARIANTS:
            raise ValueError(f"rebirth_variant must be one of {list(REBIRTH_VARIANTS)}, got {self.rebirth_variant!r}")
        layers = self.actor_layer_names
        unknown = [name for name in self.plastic_layers if name not in layers]
        if unknown or not self.plastic_layers:
            raise ValueError(
                f"plastic_layers must be a non-empty list of actor layers among {list(layers)}, "
                f"got {list(self.plastic_layers)}"
            )

    @property
    def actor_layer_names(self) -> tuple[str, ...]:
        """The actor's linear layers, input to output: fc1 … fc{len(hidden_sizes) + 1}."""
        return tuple(f"fc{i}" for i in range(1, len(self.hidden_sizes) + 2))

    def to_dict(self) -> dict:
        return asdict(self)


def _check(name: str, value: Any, ok: Callable[[Any], bool], expected: str, numeric: bool = True) -> None:
    valid = not isinstance(value, bool) and isinstance(value, (int, float))
    if numeric:
        valid = valid and math.isfinite(value)
    if not (valid and ok(value)):
        raise ValueError(f"AgentConfig.{name} must be {expected}, got {value!r}")
