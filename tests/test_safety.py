"""Issue 20: no command loses what it did not make, and damaged files are named and block only their
own run; the confirmatory study trains only from a committed tree (issue 22). Interrupts and the one
writer per run: ``tests/test_interrupts.py``."""

import json
import os
import shlex
import subprocess
import sys
from pathlib import Path
from types import MappingProxyType

import pytest
import torch

from replication.cli import main
from replication.experiments.batch import train_run
from replication.experiments.grid import run_grid
from replication.experiments.profiles import resolve_config
from replication.experiments.runs import RunInTheWay, RunSpec
from replication.experiments.store import config_differences, run_locks, run_state

REPO = Path(__file__).resolve().parents[1]
COMMITTED = REPO / "data" / "runs" / "quick" / "group1"


def _spec(output, algorithm="td3", group=1, overrides=MappingProxyType({"episodes": 6})):
    return RunSpec("smoke", group, algorithm, resolve_config("smoke", overrides), output)


def test_only_the_fields_the_user_changed_differ_from_a_committed_run():
    manifest = json.loads((COMMITTED / "td3.manifest.json").read_text())
    assert config_differences(manifest["config"], resolve_config("quick").to_dict()) == {}
    changed = resolve_config("quick", {"episodes": 10, "agent.hidden_sizes": [32, 32]}).to_dict()
    assert config_differences(manifest["config"], changed) == {
        "agent.hidden_sizes": ([64, 64], (32, 32)),
        "episodes": (1200, 10),
    }


def test_a_field_added_after_a_run_was_committed_reads_as_its_former_value():
    older = json.loads((REPO / "data/sensitivity/defaults/quick/group1/atrtd3.manifest.json").read_text())
    assert "eval_every" not in older["config"] and "kernels" not in older["config"]  # committed before both
    same = resolve_config("quick", {"episodes": 600, "kernels": "native"}).to_dict()
    assert config_differences(older["config"], same) == {}
    assert config_differences(older["config"], resolve_config("quick", {"episodes": 600}).to_dict()) == {
        "kernels": ("native", "portable")
    }


@pytest.fixture(scope="module")
def clone(tmp_path_factory):
    """A fresh clone of the repository: its committed runs are the ones at stake, not this checkout's."""
    root = tmp_path_factory.mktemp("clone") / "repo"
    subprocess.run(["git", "clone", "--quiet", str(REPO), str(root)], check=True)
    return root


def test_force_refuses_committed_runs_and_the_hint_points_elsewhere(clone, capsys):
    committed = clone / "data" / "runs" / "quick" / "group1"
    before = {p: p.read_bytes() for p in committed.glob("td3.*")}
    argv = ["train", "--algorithm", "td3", "--group", "1", "--set", "episodes=10", "--output", str(clone / "data/runs")]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "(episodes: 1200 there, 10 asked for)" in err  # and no field the user did not change
    assert "it is committed data" in err and "--output ../replication-runs" in err  # not a command that replaces it
    assert main([*argv, "--force"]) == 2  # --force alone does not replace committed data
    assert "would replace 1 committed run(s)" in capsys.readouterr().err
    grid = ["grid", "--profile", "quick", "--seeds", "2", "--force", "--output", str(clone / "data/runs")]
    assert main(grid) == 2
    assert "would replace 8 committed run(s)" in capsys.readouterr().err
    assert {p: p.read_bytes() for p in committed.glob("td3.*")} == before


def test_a_mismatch_outside_the_repository_suggests_the_command_of_that_run_with_force(tmp_path, capsys):
    train_run(_spec(tmp_path))
    argv = ["train", "--algorithm", "td3", "--group", "1", "--profile", "smoke", "--output", str(tmp_path)]
    assert main([*argv, "--set", "episodes=7"]) == 2
    hint = capsys.readouterr().err.split("to replace it: ")[1].strip()
    assert shlex.split(hint) == ["replicate", *argv[:-2], "--set=episodes=7", "--output", str(tmp_path), "--force"]


def test_train_leaves_a_run_another_process_holds_to_it(tmp_path):
    spec = _spec(tmp_path)
    argv = ["train", "--algorithm", "td3", "--group", "1", "--profile", "smoke", "--set", "episodes=6"]
    command = [sys.executable, "-m", "replication.cli", *argv, "--output", str(tmp_path)]
    with run_locks([spec]) as (mine, _):
        assert mine == [spec]
        done = subprocess.run(command, capture_output=True, text=True)
    assert done.returncode == 0 and "busy (another process holds" in done.stdout, done.stderr
    assert run_state(spec) == "missing"


@pytest.mark.slow
def test_a_damaged_checkpoint_is_named_and_blocks_only_its_run(tmp_path, capsys):
    damaged, fine = _spec(tmp_path, group=1), _spec(tmp_path, group=2)
    damaged.path(".ckpt").parent.mkdir(parents=True)
    damaged.path(".ckpt").write_bytes(b"PK\x03\x04 truncated")  # a zip archive cut short
    with pytest.raises(RuntimeError) as failed:
        run_grid([damaged, fine], jobs=1, show_progress=False)
    assert f"{damaged.path('.ckpt')} is truncated or not a checkpoint of this package" in str(failed.value)
    command = "replicate train --algorithm td3 --group 1 --profile smoke --set=episodes=6"  # that run alone
    assert f"to replace it: {command} --output {tmp_path} --force" in str(failed.value)
    assert run_state(fine) == "complete"  # the other run trained
    with pytest.raises(RunInTheWay, match="truncated"):  # alone, it is refused before any work
        run_grid([damaged], jobs=1, show_progress=False)
    torch.save({"weights": torch.zeros(2)}, damaged.path(".ckpt"))  # a torch file, but not a checkpoint of ours
    argv = ["train", "--algorithm", "td3", "--group", "1", "--profile", "smoke", "--set", "episodes=6"]
    assert main([*argv, "--output", str(tmp_path)]) == 2
    assert "td3.ckpt is not a checkpoint of this package" in capsys.readouterr().err
    assert main([*argv, "--output", str(tmp_path), "--force"]) == 0  # --force replaces it
    assert run_state(damaged) == "complete" and not damaged.path(".ckpt").exists()


def test_the_command_line_parses_without_torch_papermill_or_matplotlib():
    """--help and argument errors answer in well under a second (benchmarks/bench_cli.py): the heavy
    modules are imported by the commands that use them, not before parsing."""
    heavy = ("torch", "papermill", "matplotlib", "nbconvert")
    script = f"import sys, replication.cli; print([m for m in {heavy!r} if m in sys.modules])"
    loaded = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True).stdout
    assert loaded.strip() == "[]"
    done = subprocess.run(
        [sys.executable, "-m", "replication.cli", "grid", "--jobs", "0"], capture_output=True, text=True
    )
    assert done.returncode == 2 and "--jobs must be at least 1, got 0" in done.stderr


@pytest.mark.slow
def test_regenerate_in_a_clean_clone_leaves_git_status_empty(tmp_path):
    """The main job leaves the tree as committed: a notebook regenerated in place, the artefacts'
    list rewritten (canonical order, merged) and the report built, in a fresh clone of HEAD."""
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "--quiet", str(REPO), str(clone)], check=True)
    user = {k: v for k, v in os.environ.items() if not k.startswith("REPLICATION_")}  # not the suite's export folders
    env = {**user, "PYTHONPATH": str(clone)}  # the clone's own package
    command = [sys.executable, "-m", "replication.cli", "regenerate", "--only", "00_table1_dh_model"]
    done = subprocess.run(command, cwd=clone, env=env, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    status = subprocess.run(["git", "status", "--porcelain"], cwd=clone, capture_output=True, text=True, check=True)
    assert status.stdout == "", status.stdout


@pytest.mark.slow
def test_the_confirmatory_study_trains_only_from_a_committed_tree_and_records_an_allowed_dirty_one(tmp_path):
    """Issue 22: `replicate confirm` refuses uncommitted code or an uncommitted pre-registration, names
    them, and trains nothing; with --allow-dirty it trains and the manifests say so (git_dirty)."""
    clone = tmp_path / "clone"
    subprocess.run(["git", "clone", "--quiet", str(REPO), str(clone)], check=True)
    runs = clone / "data" / "confirmatory" / "negative_control"
    # the committed arm, removed from git's index too (the guard keeps deleted committed files); data/
    # is outside the code whose state is judged
    subprocess.run(["git", "rm", "-r", "-q", str(runs.relative_to(clone))], cwd=clone, check=True)
    env = {**os.environ, "PYTHONPATH": str(clone)}  # the clone's own package: its checkout is the one judged
    command = [sys.executable, "-m", "replication.cli", "confirm", "--arms", "negative_control", "--jobs", "1"]
    command += ["--set", "episodes=2"]

    def confirm(*extra):
        return subprocess.run([*command, *extra], cwd=clone, env=env, capture_output=True, text=True)

    outside = tmp_path / "plan.yaml"
    outside.write_text((clone / "data/confirmatory/preregistration.yaml").read_text())
    refused = confirm("--preregistration", str(outside))
    assert refused.returncode == 2 and "must be committed in the package's repository" in refused.stderr
    with (clone / "replication" / "__init__.py").open("a") as code:
        code.write("# a change\n")
    refused = confirm()
    assert refused.returncode == 2 and "not committed: replication/__init__.py" in refused.stderr
    assert not runs.exists()
    allowed = confirm("--allow-dirty")
    assert allowed.returncode == 0, allowed.stderr
    manifests = sorted(runs.rglob("td3.manifest.json"))
    assert len(manifests) == 26 and all(json.loads(m.read_text())["git_dirty"] is True for m in manifests)
    assert {json.loads(m.read_text())["group"] for m in manifests} == set(range(327, 353))
