"""The animation of the trained arms: each rollout is the evaluation episode of the run's saved final
policy, and the GIF shows every step of the longest one; nothing is retrained."""

import io

import numpy as np
import pytest
from PIL import Image

from replication.cli import main
from replication.experiments.batch import train_batch
from replication.experiments.evaluation import evaluate, evaluation_targets
from replication.experiments.profiles import resolve_config
from replication.experiments.runs import RunSpec
from replication.experiments.seeds import group_seed
from replication.publish.animation import HOLD_FRAMES, animate_reaching, final_policies, rollout

SMOKE = {"episodes": 8}


def _trained(root, algorithms=("td3", "atrtd3")):
    specs = [RunSpec("smoke", 2, a, resolve_config("smoke", SMOKE), root) for a in algorithms]
    for spec in specs:
        train_batch([spec])
    return specs


@pytest.fixture(scope="module")
def policies(tmp_path_factory):
    return final_policies(_trained(tmp_path_factory.mktemp("runs")))


@pytest.mark.slow
def test_a_rollout_is_the_evaluation_episode_of_the_final_policy(policies):
    config = resolve_config("smoke", SMOKE).env
    seed = group_seed(2)
    for policy in policies.values():
        episode = rollout(policy, config, seed)
        (evaluated,) = evaluate(policy, config, evaluation_targets(config, seed, 1)[None])[0]
        assert len(episode.theta) == evaluated["steps"] + 1 == len(episode.distance)
        assert episode.distance[-1] == pytest.approx(evaluated["final_distance"], abs=1e-12)
        assert episode.outcome == evaluated["outcome"]
        assert np.array_equal(episode.theta[0], config.home)


@pytest.mark.slow
def test_the_same_run_gives_the_same_policy(policies, tmp_path):
    again = final_policies(_trained(tmp_path, ["td3"]))["td3"]
    obs = np.random.default_rng(0).normal(size=(1, 5, 9)).astype(np.float32)
    assert np.array_equal(again(obs), policies["td3"](obs))
    assert not np.array_equal(policies["atrtd3"](obs), policies["td3"](obs))


@pytest.mark.slow
def test_the_gif_shows_every_step_of_the_longest_episode_then_holds(policies):
    config = resolve_config("smoke", SMOKE).env
    rollouts = {name: rollout(policy, config, group_seed(2)) for name, policy in policies.items()}
    data = animate_reaching(rollouts, config)
    gif = Image.open(io.BytesIO(data))
    longest = max(len(r.theta) for r in rollouts.values())
    assert gif.format == "GIF" and gif.n_frames == longest  # Pillow merges the held frames into the last
    durations = []
    for frame in range(gif.n_frames):
        gif.seek(frame)
        durations.append(gif.info["duration"])
    assert sum(durations) == (longest + HOLD_FRAMES) * 200  # 5 frames per second
    gif.seek(0)
    first = np.asarray(gif.convert("RGB"))
    gif.seek(longest - 1)
    assert not np.array_equal(first, np.asarray(gif.convert("RGB"))), "the arms should move"
    assert animate_reaching(rollouts, config) == data  # the same bytes each time


@pytest.mark.slow
def test_replicate_animate_writes_the_gif_and_rejects_bad_input_first(tmp_path, capsys):
    out = tmp_path / "arms.gif"
    runs = ["--profile", "smoke", "--set", "episodes=4", "--algorithms", "ddpg"]
    args = ["animate", *runs, "--runs", str(tmp_path / "runs"), "--output", str(out)]
    assert main(args) == 2 and "no saved policy at" in capsys.readouterr().err  # nothing is retrained
    assert main(["grid", *runs, "--groups", "1", "--jobs", "1", "--output", str(tmp_path / "runs")]) == 0
    assert main(args) == 0
    assert Image.open(out).n_frames > HOLD_FRAMES
    gif = out.read_bytes()
    assert main(args) == 2  # an existing file is not replaced without --force
    assert "exists; pass --force" in capsys.readouterr().err and out.read_bytes() == gif
    assert main([*args[:-2], "--algorithms", "ppo", "--output", str(out), "--force"]) == 2
    assert "ppo" in capsys.readouterr().err and out.read_bytes() == gif
    assert main([*args[:-1], str(tmp_path)]) == 2  # a folder, not a file
