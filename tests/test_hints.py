"""Issue 32: every hint is followed here, in a fresh clone of a scratch repository with committed smoke
runs, as a user would: no hint suggests deleting or editing a file, each names the cheapest command
that mends just the run in question, and no tracked file changes unless ``--replace-committed`` was given."""

import shlex
import shutil
import subprocess
from pathlib import Path
from types import MappingProxyType

import pytest

from replication.cli import main
from replication.experiments.batch import train_run
from replication.experiments.guard import mend_command
from replication.experiments.profiles import resolve_config
from replication.experiments.runs import RunSpec

pytestmark = pytest.mark.slow  # trains smoke runs

GIT = ["git", "-c", "user.name=test", "-c", "user.email=test@example.com"]
SMOKE = ["--profile", "smoke", "--set", "episodes=6"]
TRAIN = ["train", "--algorithm", "td3", "--group", "1", *SMOKE]
RUN = Path("data/runs/smoke/group1")


def _spec(output, algorithm="td3", overrides=MappingProxyType({"episodes": 6})):
    return RunSpec("smoke", 1, algorithm, resolve_config("smoke", overrides), Path(output))


@pytest.fixture(scope="module")
def origin(tmp_path_factory):
    """A scratch repository with two committed smoke runs of seed 1 (TD3, DDPG), as the package commits its own."""
    root = tmp_path_factory.mktemp("origin")
    subprocess.run(["git", "init", "--quiet", str(root)], check=True)
    for algorithm in ("td3", "ddpg"):
        train_run(_spec(root / "data" / "runs", algorithm))
    subprocess.run([*GIT, "-C", str(root), "add", "data"], check=True)
    subprocess.run([*GIT, "-C", str(root), "commit", "--quiet", "-m", "committed runs"], check=True)
    return root


@pytest.fixture
def clone(origin, tmp_path, monkeypatch):
    """A fresh clone of ``origin``, the working folder, as a new user's."""
    root = tmp_path / "clone"
    subprocess.run(["git", "clone", "--quiet", str(origin), str(root)], check=True)
    monkeypatch.chdir(root)
    return root


def _changed(repo: Path) -> str:
    """Tracked files that differ from the commit (``git status``, untracked files aside)."""
    status = ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=no"]
    return subprocess.run(status, capture_output=True, check=True).stdout.decode()


def _untracked(repo: Path) -> str:
    """Files in the working tree that git neither tracks nor ignores."""
    status = ["git", "-C", str(repo), "status", "--porcelain", "--untracked-files=all"]
    lines = subprocess.run(status, capture_output=True, check=True, text=True).stdout.splitlines(keepends=True)
    return "".join(line for line in lines if line.startswith("??"))


def _commands(err: str) -> list[list[str]]:
    """The commands a message offers, one a line after a colon."""
    found = []
    for line in err.splitlines():
        for start in ("replicate ", "git "):
            if f": {start}" in line:
                found.append(shlex.split(line.split(f": {start}", 1)[1], posix=True))
                found[-1].insert(0, start.strip())
    return found


def _follow(command: list[str]) -> int:
    """Run a hint's command as the user would: typed as printed, in the clone's root."""
    if command[0] == "git":
        return subprocess.run(command).returncode
    return main(command[1:])


def _refused(argv: list[str], capsys) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "delete" not in err and " rm " not in err and "edit" not in err
    return err


def test_a_changed_config_on_a_committed_run_names_the_command_that_trains_it_elsewhere(clone, capsys):
    err = _refused([*TRAIN[:-1], "episodes=7"], capsys)
    assert "made by a different config (episodes: 6 there, 7 asked for)" in err and "it is committed data" in err
    elsewhere = ["replicate", *TRAIN[:5], "--profile", "smoke", "--set=episodes=7", "--output", "../replication-runs"]
    assert _commands(err) == [elsewhere]
    assert _follow(elsewhere) == 0
    assert len((clone.parent / "replication-runs/smoke/group1/td3.csv").read_text().splitlines()) == 1 + 7
    assert _changed(clone) == "" and _untracked(clone) == ""  # the hint, typed as printed, leaves no folder behind


def test_a_deleted_manifest_of_a_committed_run_is_refused_and_restored_by_git(clone, capsys):
    """The issue's case: a user deleted a committed manifest and reran with another config; before, the
    run was retrained over the committed one."""
    (RUN / "td3.manifest.json").unlink()
    err = _refused([*TRAIN[:-1], "episodes=7"], capsys)
    assert "td3.manifest.json missing from the working tree" in err and "it is committed data" in err
    restore, elsewhere = _commands(err)
    assert restore == ["git", "checkout", "--", str(RUN / "td3.manifest.json")]
    assert elsewhere[-2:] == ["--output", "../replication-runs"] and "--set=episodes=7" in elsewhere
    assert _follow(elsewhere) == 0 and _changed(clone).strip() == f"D {RUN}/td3.manifest.json"
    assert _follow(restore) == 0 and _changed(clone) == ""
    assert main(TRAIN) == 0 and "smoke/group1/td3: complete" in capsys.readouterr().out  # as committed


def test_a_deleted_folder_of_committed_runs_is_refused_with_the_same_config_too(clone, capsys):
    shutil.rmtree(RUN)
    err = _refused(TRAIN, capsys)
    restore = _commands(err)[0]
    assert restore[:3] == ["git", "checkout", "--"] and str(RUN / "td3.csv") in restore
    assert _follow(restore) == 0
    assert "td3" not in _changed(clone) and "ddpg.csv" in _changed(clone)  # that run alone is restored


def test_a_truncated_committed_log_in_a_grid_names_that_run_alone(clone, capsys):
    log = RUN / "td3.csv"
    log.write_text("".join(log.read_text().splitlines(keepends=True)[:4]))
    grid = ["grid", "--seeds", "1", "--algorithms", "td3", "ddpg", *SMOKE, "--jobs", "1"]
    err = _refused(grid, capsys)
    assert "td3.csv has 3 episodes" in err
    restore, elsewhere = _commands(err)
    assert restore == ["git", "checkout", "--", str(log)]
    assert elsewhere[:6] == ["replicate", "train", "--algorithm", "td3", "--group", "1"]  # not the grid
    assert _follow(restore) == 0 and _changed(clone) == ""
    assert main(grid) == 0 and "2 already complete" in capsys.readouterr().out


def test_a_truncated_log_outside_git_names_the_command_that_retrains_that_run_alone(tmp_path, capsys):
    runs = tmp_path / "runs"
    for algorithm in ("td3", "ddpg"):
        train_run(_spec(runs, algorithm))
    other = {p: p.read_bytes() for p in (runs / "smoke/group1").glob("ddpg.*")}
    log = runs / "smoke/group1/td3.csv"
    log.write_text("".join(log.read_text().splitlines(keepends=True)[:4]))
    err = _refused(["grid", "--seeds", "1", "--algorithms", "td3", "ddpg", *SMOKE, "--output", str(runs)], capsys)
    (command,) = _commands(err)
    assert command == ["replicate", *TRAIN[:7], "--set=episodes=6", "--output", str(runs), "--force"]
    assert _follow(command) == 0
    assert len(log.read_text().splitlines()) == 1 + 6
    assert {p: p.read_bytes() for p in other} == other  # the other run is left alone


def test_only_replace_committed_writes_over_a_committed_run(clone, capsys):
    (RUN / "td3.manifest.json").unlink()
    _refused(TRAIN, capsys)
    assert main([*TRAIN, "--force"]) == 2  # --force alone does not either
    assert "would replace 1 committed run(s) (smoke/group1/td3)" in capsys.readouterr().err
    assert _changed(clone).strip() == f"D {RUN}/td3.manifest.json"
    assert main([*TRAIN, "--replace-committed"]) == 0
    assert f"M {RUN}/td3.manifest.json" in _changed(clone)  # retrained, as asked: a new manifest


def test_the_mend_command_of_each_kind_of_run_trains_exactly_that_run():
    from replication.experiments.readings import HELD_OUT, READINGS, reading_specs, sensitivity_specs

    sensitivity = next(s for s in sensitivity_specs([2]) if s.study == "no_tetanic")
    assert mend_command(sensitivity) == [
        "replicate",
        "train",
        "--algorithm",
        "atrtd3",
        "--group",
        "2",
        "--profile",
        "quick",
        "--set=agent.tetanic_kappa=0",
        "--set=episodes=600",
        "--set=kernels=native",
        "--output",
        "data/sensitivity/no_tetanic",
    ]  # fmt: skip  (the study trained native, before the quick profile's portable kernels)
    reading = next(iter(READINGS))
    study = reading_specs(READINGS, [reading], [3])[0]
    assert mend_command(study) == shlex.split(f"replicate study --readings {reading} --seeds 3 --output data/studies")
    held = reading_specs(HELD_OUT, None, [103], "data/held_out")[-1]
    assert mend_command(held) == [
        "replicate", "held-out", "--settings", held.study, "--seeds", "103", "--algorithms", held.algorithm,
        "--output", "data/held_out",
    ]  # fmt: skip
