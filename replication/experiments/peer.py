"""Stable-Baselines3's TD3 beside ours (issue 11): the field's reference implementation, trained on the
same task, reading and seeds, logged in our episode-log format, so that a reader can see whether our
from-scratch TD3 is weaker than it.

SB3 has no reward rewrite (Eq. 7–8): it learns from the environment's reward, λ4·r_step. Its episode
log still scores the task's reward (the rewritten one), as ours does; the fair comparison is with our
TD3 with the rewrite off (the ``no_rewrite`` reading). SB3 adds its exploration and target-smoothing
noises in the [−1, 1]-scaled action space: our σ·max_action and σ̃·max_action are σ and σ̃ there.
Its networks start from its own initialisation, not the seed's shared initial model; the seed fixes
the target and SB3's random streams. Runs are short and not checkpointed: a killed one restarts.

Stable-Baselines3 is optional (``pip install -e '.[peer]'``); it is imported when a run trains.
"""

from __future__ import annotations

import json
import time
from importlib import metadata
from typing import Any

import numpy as np
import pandas as pd

from replication.common.files import atomic_write_stored, atomic_write_text
from replication.domain.env import ReachEnv
from replication.domain.env.task import rewrite_episode_rewards
from replication.domain.metrics import episode_summary
from replication.experiments.evaluation import evaluate, evaluation_targets
from replication.experiments.readings import PEER
from replication.experiments.runs import EVAL_COLUMNS, LOG_COLUMNS, RunSpec, config_hash
from replication.experiments.seeds import group_seed

__all__ = ["PEER_INSTALL_HINT", "peer_state", "train_peer", "train_peers"]

PEER_INSTALL_HINT = "the SB3 peer needs Stable-Baselines3: pip install -e '.[peer]' (or pip install stable-baselines3)"


def _model(spec: RunSpec, env: ReachEnv) -> Any:
    try:
        from stable_baselines3 import TD3
        from stable_baselines3.common.noise import NormalActionNoise
    except ImportError:
        raise ValueError(PEER_INSTALL_HINT) from None
    agent = spec.config.agent
    if agent.actor_lr != agent.critic_lr:
        raise ValueError(f"SB3's TD3 has one learning rate; got actor {agent.actor_lr}, critic {agent.critic_lr}")
    act = env.action_space.shape[0]
    return TD3(
        "MlpPolicy",
        env,
        learning_rate=agent.actor_lr,
        buffer_size=agent.buffer_size,
        learning_starts=agent.warmup_steps,
        batch_size=agent.batch_size,
        tau=agent.tau,
        gamma=agent.gamma,
        policy_delay=agent.policy_delay,
        target_policy_noise=agent.target_noise,  # in the scaled action space (see the module note)
        target_noise_clip=agent.noise_clip,
        action_noise=NormalActionNoise(np.zeros(act), agent.exploration_noise * np.ones(act)),
        policy_kwargs={"net_arch": list(agent.hidden_sizes)},
        seed=group_seed(spec.group),
        device="cpu",
    )


def peer_state(spec: RunSpec) -> str:
    """ "complete" if the peer run's manifest says so, else "missing" (the peer does not resume)."""
    return "complete" if spec.recorded_complete else "missing"


def train_peer(spec: RunSpec, force: bool = False) -> str:
    """Train SB3's TD3 for ``spec.config.episodes`` episodes and write its episode log, timing,
    evaluations (as ours, every ``eval_every × max_steps`` steps) and manifest. Returns "complete" if
    it already was (and not ``force``), else "trained"."""
    import torch
    from stable_baselines3.common.callbacks import BaseCallback

    manifest_path = spec.path(".manifest.json")
    if not force and peer_state(spec) == "complete":
        return "complete"
    cfg = spec.config
    torch.set_num_threads(cfg.torch_threads)
    env = ReachEnv(cfg.env)
    model = _model(spec, env)
    targets = evaluation_targets(cfg.env, group_seed(spec.group), cfg.eval_targets)[None]
    rows: list[dict] = []
    timing: list[dict] = []
    evaluations: list[dict] = []

    def policy(obs: np.ndarray) -> np.ndarray:
        actions, _ = model.predict(obs.reshape(-1, obs.shape[-1]), deterministic=True)
        return actions.reshape(*obs.shape[:-1], -1)

    class Log(BaseCallback):
        def _on_training_start(self) -> None:
            self.rewards: list[float] = []
            self.clock = time.perf_counter()

        def _on_step(self) -> bool:
            self.rewards.append(float(self.locals["rewards"][0]))
            steps = self.num_timesteps
            if cfg.eval_every and steps % (cfg.eval_every * cfg.env.max_steps) == 0:
                counts = {"env_steps": steps, "episodes": len(rows)}
                evaluations.extend({**counts, **row} for row in evaluate(policy, cfg.env, targets)[0])
            if self.locals["dones"][0]:
                info = self.locals["infos"][0]
                rewritten = rewrite_episode_rewards(
                    self.rewards, info["R_joint_vel"], cfg.env.joint_velocity_reward_weight
                )
                row: dict[str, Any] = {"episode": len(rows) + 1}
                row.update(episode_summary(rewritten, [info["distance"]], [info["final_omega"]], info["outcome"]))
                row.update(
                    episode_return=float(np.sum(self.rewards)), rebirths=0, env_steps=steps, updates=model._n_updates
                )
                rows.append(row)
                now = time.perf_counter()
                timing.append({"episode": len(rows), "seconds": now - self.clock})
                self.clock, self.rewards = now, []
            return len(rows) < cfg.episodes

    started = pd.Timestamp.now(tz="UTC").isoformat(timespec="seconds")
    model.learn(total_timesteps=cfg.episodes * cfg.env.max_steps + cfg.agent.warmup_steps, callback=Log())
    if len(rows) < cfg.episodes:
        raise RuntimeError(f"{spec.name}: SB3 stopped after {len(rows)} of {cfg.episodes} episodes")
    _write(spec, ".csv", pd.DataFrame(rows, columns=list(LOG_COLUMNS)), "%.9g")
    _write(spec, ".timing.csv", pd.DataFrame(timing), "%.6f")
    if cfg.eval_every:
        _write(spec, ".eval.csv", pd.DataFrame(evaluations, columns=list(EVAL_COLUMNS)), "%.9g")
    manifest = {
        "run": spec.name,
        "algorithm": PEER,
        "group": spec.group,
        "seed": group_seed(spec.group),
        "status": "complete",
        "episodes_done": len(rows),
        "config_hash": config_hash(cfg),
        "config": cfg.to_dict(),
        "peer": {"stable_baselines3": metadata.version("stable_baselines3"), "reward_rewrite": False},
        "started": started,
        "finished": pd.Timestamp.now(tz="UTC").isoformat(timespec="seconds"),
    }
    atomic_write_text(manifest_path, json.dumps(manifest, indent=2) + "\n")
    return "trained"


def _write(spec: RunSpec, suffix: str, frame: pd.DataFrame, float_format: str) -> None:
    text = frame.to_csv(index=False, float_format=float_format, lineterminator="\n")
    atomic_write_stored(spec.path(suffix), text.encode())


def train_peers(specs: list[RunSpec], force: bool = False) -> list[str]:
    """Train every peer run of ``specs`` that no other process holds (:func:`train_peer`, one after
    another, with a progress bar); each run's result, BUSY for those another process holds."""
    from tqdm import tqdm

    from replication.experiments.runs import BUSY
    from replication.experiments.store import run_locks

    with run_locks(specs) as (mine, busy):  # one writer per run
        results = [train_peer(spec, force=force) for spec in tqdm(mine, desc="SB3 TD3 (peer)", unit="run")]
    return [*results, *[BUSY] * len(busy)]
