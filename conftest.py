"""Loaded before any test or notebook is collected (the repository root's conftest).

The notebooks export their figures and tables to ``REPLICATION_FIGURES_DIR`` / ``REPLICATION_TABLES_DIR``
when those are set (their parameters cells read them): nbval's runs write to a temporary folder, never
over the committed artefacts. ``tests/test_tree.py`` runs last and checks that the suite left
``git status`` as it found it.
"""

import os
import subprocess
import tempfile

import pytest

_EXPORTS = tempfile.mkdtemp(prefix="replication-test-exports-")
os.environ["REPLICATION_FIGURES_DIR"] = os.path.join(_EXPORTS, "figures")
os.environ["REPLICATION_TABLES_DIR"] = os.path.join(_EXPORTS, "tables")

TREE_TEST = "test_the_suite_leaves_the_working_tree_as_it_found_it"


def git_status() -> str:
    """``git status --porcelain`` of the repository (every tracked change and untracked file)."""
    root = os.path.dirname(os.path.abspath(__file__))
    result = subprocess.run(
        ["git", "status", "--porcelain", "--untracked-files=all"], cwd=root, capture_output=True, text=True
    )
    return result.stdout if result.returncode == 0 else f"git status failed: {result.stderr}"


def pytest_sessionstart(session):
    session.config.git_status_before = git_status()


@pytest.fixture
def working_tree_changes(request):
    """The lines of ``git status`` that differ from the session's start (a function: call it when needed)."""
    return lambda: sorted(set(request.config.git_status_before.splitlines()) ^ set(git_status().splitlines()))


def pytest_collection_modifyitems(session, config, items):
    """The working-tree check runs after everything else, notebooks included."""
    last = [item for item in items if item.name == TREE_TEST]
    items[:] = [item for item in items if item.name != TREE_TEST] + last
