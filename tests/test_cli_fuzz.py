"""Issue 44: no input to any command prints a traceback. Hypothesis draws command lines from the
parser's own grammar (every command, its options, their values right, wrong or absurd); each either
reaches the command's work (stubbed here, so that nothing trains or writes), or is refused with a
one-line error and exit code 2 (argparse's usage line before it, for what argparse refuses)."""

import argparse
import contextlib
import io

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from replication.cli import build_parser, main


class Reached(Exception):
    """The command got past its checks to its work."""


def _reached(*args, **kwargs):
    raise Reached


WORK = [  # where each command's long work starts, after its checks
    "replication.experiments.commands.train_all",
    "replication.experiments.commands.train_here",
    "replication.experiments.commands.trial_trainer",
    "replication.experiments.tuning.tune",
    "replication.experiments.tuning.write_tuned_constants",
    "replication.experiments.peer.train_peers",
    "replication.experiments.ray_executor.RayExecutor",
    "replication.publish.readme.rewrite_pages",
    "replication.publish.site.build_site",
    "replication.publish.animation.write_animation",
    "replication.publish.regenerate.regenerate",
    "replication.analysis.verification.verification_report",
    "replication.analysis.verification.verify_golden",
]

WORDS = [
    "0", "-1", "1", "3", "101", "1e9", "nan", "x", "smoke", "quick", "td3", "atrtd3", "td3_256", "tuned", "local",
    "ray", "comparison", "episodes=7", "agent.tetanic_kappa=2", "env.nonsense=1", "nonsense=1", "=1", "a file",
    "nowhere/plan.yaml", "README.md", "afile", "", "🙂", "--", "-",
]  # fmt: skip
"""Values right for some option, wrong for most (relative paths only: the test runs as root)."""
TOKENS = st.one_of(
    st.sampled_from(WORDS),
    st.text(alphabet=st.characters(codec="utf-8", exclude_categories=("Cs",)), max_size=6),
)


def _commands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    sub = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(sub.choices)


COMMANDS = _commands()


@st.composite
def command_lines(draw) -> list[str]:
    name = draw(st.sampled_from(sorted(COMMANDS)))
    options = [a for a in COMMANDS[name]._actions if a.option_strings and a.dest != "help"]
    argv = [name]
    for action in draw(st.lists(st.sampled_from(options), max_size=4)) if options else []:
        argv.append(draw(st.sampled_from(action.option_strings)))
        if action.nargs == 0:
            continue
        right = [str(c) for c in action.choices] if action.choices else []
        value = st.sampled_from(right) | TOKENS if right else TOKENS
        count = draw(st.integers(0, 3)) if action.nargs in ("*", "+") else 1
        argv += [draw(value) for _ in range(count)]
    if draw(st.booleans()):
        argv += draw(st.lists(TOKENS, max_size=2))  # stray words
    return argv


@pytest.fixture
def stubbed(monkeypatch, tmp_path):
    """The commands' work stubbed out, in an empty folder (with one plain file, ``afile``)."""
    for target in WORK:
        monkeypatch.setattr(target, _reached)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("not a folder, not a plan\n")
    return tmp_path


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(argv=command_lines())
def test_no_command_line_prints_a_traceback(stubbed, argv):
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except Reached:
            return
        except SystemExit as exit_:  # argparse: usage, then one error line
            code = exit_.code
    message = err.getvalue()
    assert "Traceback" not in message, (argv, message)
    if code == 2:
        errors = [line for line in message.splitlines() if "error:" in line]
        assert len(errors) == 1, (argv, message)
    else:
        assert code in (0, 1), (argv, code, message)
