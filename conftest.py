"""Loaded before any test or notebook is collected (the repository root's conftest).

The notebooks export their figures and tables to ``REPLICATION_FIGURES_DIR`` / ``REPLICATION_TABLES_DIR``
when those are set (their parameters cells read them): nbval's runs write to a temporary folder, never
over the committed artefacts. When the whole session has ended (every worker's tests, under
pytest-xdist, and every notebook), :func:`pytest_sessionfinish` checks that the suite left ``git status``
as it found it, and fails the run otherwise (``tests/test_tree.py`` tests that check).
"""

import os
import subprocess
import tempfile

import pytest

pytest_plugins = ["pytester"]  # tests/test_tree.py runs inner sessions

_EXPORTS = tempfile.mkdtemp(prefix="replication-test-exports-")
os.environ["REPLICATION_FIGURES_DIR"] = os.path.join(_EXPORTS, "figures")
os.environ["REPLICATION_TABLES_DIR"] = os.path.join(_EXPORTS, "tables")

ROOT = os.path.dirname(os.path.abspath(__file__))
_BEFORE = pytest.StashKey[str]()  # git status at the session's start, on the controller


def git_status(root: str = ROOT) -> str:
    """``git status --porcelain`` of the repository at ``root`` (every tracked change and untracked file);
    nothing to compare where ``root`` is not a repository's top level but a copy inside one (mutmut's
    ``mutants/``, whose enclosing checkout other work may change meanwhile)."""
    top = subprocess.run(["git", "rev-parse", "--show-toplevel"], cwd=root, capture_output=True, text=True)
    if top.returncode == 0 and os.path.realpath(top.stdout.strip()) != os.path.realpath(root):
        return f"{root} is a copy inside the repository at {top.stdout.strip()}"
    result = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=all"], cwd=root, capture_output=True, text=True
    )
    return result.stdout if result.returncode == 0 else f"git status failed: {result.stderr}"


def tree_changes(before: str, after: str) -> list[str]:
    """The lines of ``git status`` that differ between ``before`` and ``after``."""
    return sorted(set(before.splitlines()) ^ set(after.splitlines()))


def _is_controller(config: pytest.Config) -> bool:
    return not hasattr(config, "workerinput")  # an xdist worker has it; the controller or a plain run does not


def pytest_sessionstart(session):
    if _is_controller(session.config):
        session.config.stash[_BEFORE] = git_status()


def pytest_sessionfinish(session, exitstatus):
    """The working-tree check, once, after everything else: a changed or new file fails the run."""
    if not _is_controller(session.config) or _BEFORE not in session.config.stash:
        return
    changed = tree_changes(session.config.stash[_BEFORE], git_status())
    if changed:
        reporter = session.config.pluginmanager.get_plugin("terminalreporter")
        message = "the test suite changed the working tree:\n" + "\n".join(changed)
        if reporter is not None:
            reporter.write_sep("=", "working tree changed", red=True)
            reporter.write_line(message)
        session.exitstatus = pytest.ExitCode.TESTS_FAILED
