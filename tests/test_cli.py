"""The ``replicate`` command and papermill execution: failures are reported, nothing is lost."""

import json
from pathlib import Path

import nbformat
import pytest

from replication.cli import main
from replication.publish.notebooks import NotebookFailed, execute_notebook


def _notebook(path, *sources):
    cells = [nbformat.v4.new_code_cell("x = 1", metadata={"tags": ["parameters"]})]
    cells += [nbformat.v4.new_code_cell(s) for s in sources]
    nb = nbformat.v4.new_notebook(cells=cells)
    nb.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(nb, path)
    return path


@pytest.mark.slow
def test_regenerate_writes_artefacts_with_their_notebook_and_data(tmp_path, capsys):
    notebooks = tmp_path / "nb"
    notebooks.mkdir()
    source = nbformat.v4.new_notebook(
        cells=[
            nbformat.v4.new_code_cell(
                'figures_dir = "../figures"\nprofile = "quick"', metadata={"tags": ["parameters"]}
            ),
            nbformat.v4.new_code_cell(
                "from pathlib import Path\n"
                "Path(figures_dir).mkdir(parents=True, exist_ok=True)\n"
                'Path(figures_dir, profile + ".txt").write_text(profile)'
            ),
        ]
    )
    source.metadata["kernelspec"] = {"name": "python3", "display_name": "Python 3", "language": "python"}
    nbformat.write(source, notebooks / "00_writes.ipynb")
    out = tmp_path / "out"
    stale = out / "notebooks" / ".00_writes.abc123.ipynb"  # what a regenerate killed with -9 leaves
    stale.parent.mkdir(parents=True)
    stale.write_text("{}")
    assert (
        main(["regenerate", "--profile", "smoke", "--no-train", "--notebooks", str(notebooks), "--out", str(out)]) == 0
    )
    assert not stale.exists() and not list((out / "notebooks").glob(".*.ipynb"))
    assert (out / "figures" / "smoke.txt").read_text() == "smoke"  # the profile reached the notebook as a parameter
    assert "[1/1] executing 00_writes.ipynb" in capsys.readouterr().out  # not a terminal: a plain line per notebook
    manifest = json.loads((out / "artefacts.json").read_text())
    paths = {a["path"]: a for a in manifest["artefacts"]}
    figure = paths[str(out / "figures" / "smoke.txt")]
    assert figure["notebook"] == "00_writes.ipynb" and len(figure["sha256"]) == 64
    assert str(out / "notebooks" / "00_writes.ipynb") in paths
    assert nbformat.read(notebooks / "00_writes.ipynb", as_version=4).cells[1].outputs == []  # the source is left alone

    # --only re-lists its own notebook's artefacts and keeps the others' entries
    nbformat.write(source, notebooks / "01_also.ipynb")
    regenerate = ["regenerate", "--profile", "smoke", "--no-train", "--notebooks", str(notebooks), "--out", str(out)]
    first = (out / "notebooks" / "00_writes.ipynb").read_bytes()
    assert main(regenerate) == 0
    assert (out / "notebooks" / "00_writes.ipynb").read_bytes() == first  # a rerun stores the same notebook
    assert '"id": "injected-parameters"' in first.decode()  # papermill's random id made fixed
    assert main([*regenerate, "--only", "01_also"]) == 0
    listed = {a["notebook"] for a in json.loads((out / "artefacts.json").read_text())["artefacts"]}
    assert listed == {"00_writes.ipynb", "01_also.ipynb"}


@pytest.mark.slow
def test_execute_notebook_injects_parameters_and_strips_timings(tmp_path, capfd):
    path = _notebook(tmp_path / "00_ok.ipynb", "print(x * 2)")
    execute_notebook(path, parameters={"x": 21})
    assert "without encryption" not in capfd.readouterr().err  # the kernel's start-up warning (its own log)
    nb = nbformat.read(path, as_version=4)
    assert nb.cells[-1].outputs[0]["text"] == "42\n"
    assert nb.metadata["papermill"] == {"parameters": {"x": 21}}
    assert all("papermill" not in c.metadata and "execution" not in c.metadata for c in nb.cells)
    assert path.stat().st_mode & 0o777 == 0o644  # readable by all, like the committed notebooks


@pytest.mark.slow
def test_a_kernel_that_ran_its_notebook_is_shut_down_without_an_interrupt(tmp_path, capfd):
    """Issue 32: jupyter_client interrupts a kernel (SIGINT) before asking it to shut down; one still
    finishing a message then logged "KeyboardInterrupt caught in kernel." at ERROR in a successful
    regenerate. Here the kernel keeps a SIGINT handler that leaves a mark: no SIGINT may reach it."""
    marker = tmp_path / "interrupted"
    keep_handler = (
        "import signal\nfrom pathlib import Path\n"
        "get_ipython().kernel.pre_handler_hook = lambda: None  # the handler stays through later messages\n"
        "get_ipython().kernel.post_handler_hook = lambda: None\n"
        f"signal.signal(signal.SIGINT, lambda *_: Path({str(marker)!r}).write_text('SIGINT'))"
    )
    execute_notebook(_notebook(tmp_path / "00_quiet.ipynb", keep_handler, "print('done')"))
    assert nbformat.read(tmp_path / "00_quiet.ipynb", as_version=4).cells[-1].outputs[0]["text"] == "done\n"
    assert not marker.exists()
    assert "KeyboardInterrupt" not in capfd.readouterr().err


@pytest.mark.slow
def test_failing_notebook_keeps_the_original_and_names_the_cell(tmp_path, capsys):
    _notebook(tmp_path / "00_good.ipynb", "print('fine')")  # regenerated below
    bad = _notebook(tmp_path / "01_bad.ipynb", "y = 2", "raise RuntimeError('boom')")
    before = bad.read_text()
    with pytest.raises(NotebookFailed) as failure:
        execute_notebook(bad)
    assert failure.value.cell == 2 and "RuntimeError: boom" in str(failure.value)
    assert bad.read_text() == before
    assert (tmp_path / "01_bad.failed.ipynb").exists()

    out = tmp_path / "out"
    assert main(["regenerate", "--no-train", "--notebooks", str(tmp_path), "--out", str(out)]) == 1
    err = capsys.readouterr().err
    assert "01_bad.ipynb failed in cell 2: RuntimeError: boom" in err
    assert nbformat.read(out / "notebooks" / "00_good.ipynb", as_version=4).cells[-1].outputs[0]["text"] == "fine\n"
    manifest = json.loads((out / "artefacts.json").read_text())
    assert [a["notebook"] for a in manifest["artefacts"]] == ["00_good.ipynb"] and len(manifest["failed"]) == 1


def test_regenerate_rejects_an_output_that_is_a_file_before_running(tmp_path, capsys):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert main(["regenerate", "--output", str(blocker), "--out", str(tmp_path / "out")]) == 2
    assert f"output directory {str(blocker)!r} cannot be written" in capsys.readouterr().err


def test_regenerate_rejects_unknown_input_before_running(tmp_path, capsys):
    assert main(["regenerate", "--notebooks", str(tmp_path / "missing")]) == 2
    assert "does not exist" in capsys.readouterr().err
    _notebook(tmp_path / "00_only.ipynb", "pass")
    assert main(["regenerate", "--notebooks", str(tmp_path), "--only", "99_nope"]) == 2
    assert "unknown notebook(s) ['99_nope']" in capsys.readouterr().err
    assert main(["regenerate", "--profile", "huge", "--notebooks", str(tmp_path)]) == 2
    assert "unknown profile 'huge'" in capsys.readouterr().err


def test_every_subcommand_has_a_description_and_every_option_a_help():
    import argparse

    from replication.cli import build_parser

    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    for name, command in commands.choices.items():
        assert command.description, f"replicate {name} has no description"
        bare = [a.option_strings for a in command._actions if a.option_strings and not a.help]
        assert not bare, f"replicate {name}: options without help {bare}"


def test_every_file_or_section_a_help_text_names_exists():
    """Issue 32: the --set help pointed at "the README's 'Our interpretations'", which moved to docs/method.md."""
    import argparse

    from replication.cli import SET_HELP, build_parser
    from replication.publish.pointers import broken_references

    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    texts = [parser.description or ""]
    for command in commands.choices.values():
        texts += [command.description or "", *(a.help or "" for a in command._actions)]
    texts += [a.help or "" for a in commands._choices_actions]
    root = Path(__file__).resolve().parents[1]
    assert SET_HELP in texts and "docs/method.md's 'Our interpretations'" in SET_HELP
    assert [problem for text in texts for problem in broken_references(text, root)] == []


def test_adjacent_stream_outputs_are_merged_so_reruns_store_the_same_notebook():
    from nbformat.v4 import new_output

    from replication.publish.notebooks import merged_streams

    split = [
        new_output("stream", name="stdout", text="16 runs, 1200 "),
        new_output("stream", name="stdout", text="episodes each\n"),
        new_output("stream", name="stderr", text="warning\n"),
        new_output("display_data", data={"text/plain": "x"}),
        new_output("stream", name="stdout", text="after\n"),
    ]
    merged = merged_streams(split)
    assert [o.get("name") for o in merged] == ["stdout", "stderr", None, "stdout"]
    assert merged[0]["text"] == "16 runs, 1200 episodes each\n"
    assert merged_streams([new_output("stream", name="stdout", text="16 runs, 1200 episodes each\n")]) == merged[:1]


def test_no_committed_notebook_stores_stderr():
    """A warning stored in a checked cell names this checkout's paths (its venv), so nbval fails on any
    other checkout: the library keeps warnings out of the notebooks."""
    for path in sorted((Path(__file__).resolve().parents[1] / "notebooks").glob("[0-9]*.ipynb")):
        cells = nbformat.read(path, as_version=4).cells
        stderr = [
            i for i, c in enumerate(cells) if c.cell_type == "code" for o in c.outputs if o.get("name") == "stderr"
        ]
        assert not stderr, f"{path.name}: cells {stderr} store stderr"


def test_version_is_the_packages_and_the_citation_and_changelog_name_it(capsys):
    import tomllib
    from pathlib import Path

    root = Path(__file__).resolve().parents[1]
    version = tomllib.loads((root / "pyproject.toml").read_text())["project"]["version"]
    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and capsys.readouterr().out.strip() == f"replicate {version}"
    assert f"version: {version}" in (root / "CITATION.cff").read_text()
    assert f"## {version.removesuffix('.dev0')}" in (root / "CHANGELOG.md").read_text()
    assert (root / "LICENSE").read_text().startswith("MIT License")


@pytest.mark.parametrize(
    ("content", "said"),
    [
        (None, "no pre-registration at {path}; expected a YAML file of the plan's fields"),
        ("# Title\n\nsome: [text\n", "{path} is not valid YAML at line 4; expected a YAML file of the plan's fields"),
        ("- a list\n", "{path}: a pre-registration is a mapping of fields, got list"),
        ("question: why\n", "{path}: "),
    ],
)
def test_a_bad_plan_file_is_one_line_naming_it_and_the_expected_form(tmp_path, capsys, content, said):
    path = tmp_path / "plan.yaml"
    if content is not None:
        path.write_text(content)
    assert main(["confirm", "--preregistration", str(path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("replicate: error: " + said.format(path=path)) and err.count("\n") == 1


def test_verify_with_nothing_to_verify_fails_and_says_what_it_looked_for(tmp_path, capsys):
    assert main(["verify", "--runs", str(tmp_path / "nothing")]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"replicate: error: no committed run to verify under {tmp_path / 'nothing'}: expected")
