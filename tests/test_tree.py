"""The test suite writes only to temporary folders (issue 12): the root conftest's session-finish hook
compares ``git status`` before and after the whole run (every xdist worker's tests and every notebook)
and fails it on any change. Here, that check, on scratch repositories."""

import importlib.util
import subprocess
from pathlib import Path

import pytest

CONFTEST = Path(__file__).resolve().parents[1] / "conftest.py"
GIT = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]


def _root_conftest():
    spec = importlib.util.spec_from_file_location("root_conftest", CONFTEST)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _commit_all(repo: Path) -> None:
    subprocess.run(["git", "init", "-q", str(repo)], check=True)
    subprocess.run([*GIT, "add", "."], cwd=repo, check=True)
    subprocess.run([*GIT, "commit", "-q", "-m", "x"], cwd=repo, check=True)


def test_the_tree_check_names_a_new_a_changed_and_a_deleted_file(tmp_path):
    root = _root_conftest()
    for name in ("kept.txt", "changed.txt", "deleted.txt"):
        (tmp_path / name).write_text(name)
    _commit_all(tmp_path)
    before = root.git_status(str(tmp_path))
    assert root.tree_changes(before, root.git_status(str(tmp_path))) == []
    (tmp_path / "changed.txt").write_text("other")
    (tmp_path / "deleted.txt").unlink()
    (tmp_path / "new" / "deep").mkdir(parents=True)
    (tmp_path / "new" / "deep" / "file.png").write_bytes(b"x")
    after = root.git_status(str(tmp_path))
    assert root.tree_changes(before, after) == [" D deleted.txt", " M changed.txt", "?? new/deep/file.png"]


@pytest.mark.parametrize("workers", [[], ["-p", "xdist", "-n", "2"]], ids=["plain", "xdist"])
def test_a_run_that_writes_into_the_tree_fails_once_every_worker_is_done(
    pytester: pytest.Pytester, monkeypatch: pytest.MonkeyPatch, workers: list[str]
):
    """The hook as pytest runs it: an inner session in a scratch repository, with the root conftest,
    whose one test writes a stray file and whose other test passes (no other plugin loads: faster)."""
    monkeypatch.setenv("PYTEST_DISABLE_PLUGIN_AUTOLOAD", "1")
    pytester.makeconftest(CONFTEST.read_text())
    pytester.makepyfile(
        test_writes="def test_writes():\n    open('stray.txt', 'w').write('x')\n",
        test_passes="def test_passes():\n    assert True\n",
    )
    _commit_all(pytester.path)
    result = pytester.runpytest_subprocess("-p", "no:cacheprovider", *workers)
    result.assert_outcomes(passed=2)
    assert result.ret == pytest.ExitCode.TESTS_FAILED
    result.stdout.fnmatch_lines(["*working tree changed*", "?? stray.txt"])


def test_a_copy_inside_the_repository_is_not_checked_as_the_repository(tmp_path):
    """mutmut runs the suite from ``mutants/``, a copy inside the checkout: the checkout's own changes
    are not the suite's doing, so the copy has nothing to compare."""
    root = _root_conftest()
    repo = tmp_path / "repo"
    (repo / "mutants").mkdir(parents=True)
    (repo / "a.txt").write_text("a")
    _commit_all(repo)
    (repo / "a.txt").write_text("changed by other work")
    assert root.git_status(str(repo)) == " M a.txt\n"
    inside = root.git_status(str(repo / "mutants"))
    assert (
        inside.endswith(f"is a copy inside the repository at {repo}")
        and root.git_status(str(repo / "mutants")) == inside
    )
