"""The artefacts' manifest (``artefacts.json``, issue 20): written in one canonical order, so that a
rerun gives the same bytes; a partial or failed regenerate merges into it and drops nothing it did not
regenerate; a regenerate that stops midway leaves it as it was. The notebooks' execution is faked
here (papermill's is tested in test_cli.py), so that these tests take milliseconds."""

import json
import lzma
import random
from pathlib import Path

import pytest

import replication.publish.regenerate as regenerate_module
from replication.publish.notebooks import NotebookFailed
from replication.publish.regenerate import manifest_text, merge_manifest, regenerate, write_manifest

NOTEBOOKS = ["00_tables.ipynb", "01_figures.ipynb", "10_readings.ipynb"]


def _manifest() -> dict:
    entries = [
        {"path": f"figures/{stem}_{i}.png", "sha256": f"{i:064x}", "notebook": f"{stem}.ipynb", "data": ["b", "a", "b"]}
        for stem in ("00_tables", "01_figures")
        for i in range(3)
    ]
    entries += [{"path": "notebooks/00_tables.ipynb", "sha256": "f" * 64, "notebook": "00_tables.ipynb", "data": []}]
    return {
        "profile": "smoke",
        "config_of_runs": {"episodes": 10, "agent": {"gamma": 0.99, "tau": 0.005}},
        "data_sha256": {"data/runs/smoke/g1/td3.csv": "1" * 64, "data/studies": "2" * 64},
        "artefacts": entries,
        "failed": ["01_figures.ipynb failed in cell 2: E", "00_tables.ipynb failed in cell 1: E"],
    }


def _shuffled(manifest: dict, rng: random.Random) -> dict:
    """The same manifest, its entries, inputs, failures and every object's keys in another order."""

    def keys_shuffled(value):
        if isinstance(value, dict):
            items = list(value.items())
            rng.shuffle(items)
            return {k: keys_shuffled(v) for k, v in items}
        return value

    shuffled = keys_shuffled(manifest)
    for field in ("artefacts", "failed"):
        rng.shuffle(shuffled[field])
    for entry in shuffled["artefacts"]:
        rng.shuffle(entry["data"])
    return shuffled


def test_the_manifest_bytes_do_not_depend_on_the_order_its_entries_came_in(tmp_path):
    manifest = _manifest()
    expected = manifest_text(manifest)
    rng = random.Random(20)
    for i in range(20):
        assert manifest_text(_shuffled(manifest, rng)) == expected
        write_manifest(tmp_path / f"{i}.json", _shuffled(manifest, rng))
        assert (tmp_path / f"{i}.json").read_text() == expected
    listed = json.loads(expected)
    assert [(a["notebook"], a["path"]) for a in listed["artefacts"]] == sorted(
        (a["notebook"], a["path"]) for a in manifest["artefacts"]
    )
    assert listed["failed"] == sorted(manifest["failed"]) and all(
        a["data"] == sorted(a["data"]) for a in listed["artefacts"]
    )
    assert list(listed) == sorted(listed) and list(listed["config_of_runs"]) == sorted(listed["config_of_runs"])


def test_a_partial_manifest_merges_into_the_previous_one_and_drops_nothing_it_did_not_regenerate():
    previous = {**_manifest(), "note": "a top-level field the writer does not know"}
    new = {
        "profile": "smoke",
        "config_of_runs": previous["config_of_runs"],
        "data_sha256": {"data/runs/smoke/g1/td3.csv": "3" * 64},  # no studies' digest: notebook 10 did not run
        "artefacts": [
            {"path": "figures/01_figures_0.png", "sha256": "4" * 64, "notebook": "01_figures.ipynb", "data": []}
        ],
        "failed": [],
    }
    merged = merge_manifest(previous, new, ["01_figures.ipynb"])
    assert merged["note"] == previous["note"]
    assert merged["data_sha256"] == {"data/runs/smoke/g1/td3.csv": "3" * 64, "data/studies": "2" * 64}
    by_path = {a["path"]: a for a in merged["artefacts"]}
    assert by_path["figures/01_figures_0.png"]["sha256"] == "4" * 64
    assert "figures/01_figures_1.png" not in by_path  # notebook 01 ran again and no longer writes it
    assert {p for p, a in by_path.items() if a["notebook"] == "00_tables.ipynb"} == {
        a["path"] for a in previous["artefacts"] if a["notebook"] == "00_tables.ipynb"
    }
    assert merged["failed"] == ["00_tables.ipynb failed in cell 1: E"]  # 01 succeeded now; 00 did not run


# regenerate() itself, with papermill's execution replaced by a function that writes each notebook's
# artefacts: a figure per notebook, and the executed notebook; notebook 10 reads the studies.


def _declared(path: str) -> dict:
    declared = {"runs_dir": {"default": "'../data/runs'"}, "figures_dir": {"default": "'../figures'"}}
    if Path(path).name.startswith(("01_", "10_")):
        declared["studies_dir"] = {"default": "'../data/studies'"}
    return declared


def _notebook(reads: list[str]) -> dict:
    return {"cells": [], "metadata": {"replication": {"reads": reads}}, "nbformat": 4, "nbformat_minor": 5}


class _FakeExecution:
    def __init__(self, figures: Path):
        self.figures = figures
        self.version = "v1"
        self.raises: dict[str, BaseException] = {}
        self.sites: list[Path] = []

    def __call__(self, path, parameters=None, output=None):
        path, output = Path(path), Path(output)
        self.figures.mkdir(parents=True, exist_ok=True)
        (self.figures / f"{path.stem}.png").write_text(f"{path.stem} {self.version}")
        if path.name in self.raises:
            raise self.raises[path.name]
        output.parent.mkdir(parents=True, exist_ok=True)
        output.write_text(f"executed {path.name} {self.version}")
        return output


@pytest.fixture
def fake(tmp_path, monkeypatch):
    """A folder of notebooks, runs and studies to regenerate from, the fake execution, and the call."""
    notebooks = tmp_path / "notebooks"
    notebooks.mkdir()
    for name in NOTEBOOKS:  # each reads the runs; 01 and 10 the studies too
        reads = ["runs", "studies"] if name.startswith(("01_", "10_")) else ["runs"]
        (notebooks / name).write_text(json.dumps(_notebook(reads)))
    runs = tmp_path / "runs"
    (runs / "smoke" / "group1").mkdir(parents=True)
    (runs / "smoke" / "group1" / "td3.csv").write_text("episode,reward\n0,1\n")
    studies = tmp_path / "studies"
    studies.mkdir()
    (studies / "reading.csv.xz").write_bytes(lzma.compress(b"study"))
    out = tmp_path / "out"
    execution = _FakeExecution(out / "figures")
    monkeypatch.setattr(regenerate_module, "execute_notebook", execution)
    monkeypatch.setattr(regenerate_module.papermill, "inspect_notebook", _declared)
    sites = execution.sites  # the site is built once every notebook ran (tests/publish/test_site.py builds one)
    monkeypatch.setattr(regenerate_module, "build_site", lambda out, *paths: sites.append(out) or out / "index.html")

    def run(only=None):
        return regenerate("smoke", notebooks=notebooks, runs=runs, out=out, only=only, train=False, studies=studies)

    return out / "artefacts.json", execution, run


def test_a_full_regenerate_and_one_of_every_notebook_in_any_order_write_the_same_bytes(fake):
    listing, execution, run = fake
    assert run() == 0
    assert execution.sites == [listing.parent / "site"]  # built once every notebook ran
    full = listing.read_bytes()
    inputs = {a["notebook"]: a["data"] for a in json.loads(full)["artefacts"]}
    runs, studies = str(listing.parent.parent / "runs/smoke/group1/td3.csv"), str(listing.parent.parent / "studies")
    assert inputs == {
        "00_tables.ipynb": [runs],
        "01_figures.ipynb": [runs, studies],
        "10_readings.ipynb": [runs, studies],
    }
    assert run() == 0
    assert listing.read_bytes() == full
    assert run(only=[Path(n).stem for n in reversed(NOTEBOOKS)]) == 0
    assert listing.read_bytes() == full
    listing.unlink()
    assert run(only=[Path(n).stem for n in reversed(NOTEBOOKS)]) == 0
    assert listing.read_bytes() == full


def test_regenerate_counts_its_notebooks_and_estimates_the_time_left(fake, capsys, monkeypatch):
    """Issue 32: one line per notebook outside a terminal, with its count and, after the first, an ETA."""
    from replication.publish.regenerate import progress_line

    assert progress_line(0, 14, "00_table1.ipynb", 0.0) == "[1/14] executing 00_table1.ipynb"
    assert progress_line(3, 14, "03_fig8.ipynb", 90.0) == "[4/14] executing 03_fig8.ipynb (eta 5 min 30 s)"
    assert progress_line(1, 2, "x.ipynb", 4000.0) == "[2/2] executing x.ipynb (eta 1 h 06 min)"
    listing, _, run = fake
    executed = listing.parent / "notebooks"
    clock = lambda: 20.0 * len(list(executed.glob("*.ipynb")))  # noqa: E731 - each notebook takes 20 s
    monkeypatch.setattr(regenerate_module.time, "perf_counter", clock)
    assert run() == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if "executing" in line]
    assert lines == [
        "[1/3] executing 00_tables.ipynb",
        "[2/3] executing 01_figures.ipynb (eta 40 s)",
        "[3/3] executing 10_readings.ipynb (eta 20 s)",
    ]


def test_a_partial_regenerate_keeps_the_other_notebooks_entries_and_the_top_level_fields(fake):
    listing, execution, run = fake
    assert run() == 0
    before = json.loads(listing.read_text())
    assert str(listing.parent.parent / "studies") in before["data_sha256"]  # notebook 10's digest
    listing.write_text(json.dumps({**before, "note": "kept"}))
    execution.version = "v2"
    assert run(only=["01_figures"]) == 0
    after = json.loads(listing.read_text())
    assert after["note"] == "kept" and after["data_sha256"] == before["data_sha256"]
    changed = {a["path"] for a in after["artefacts"]} ^ {a["path"] for a in before["artefacts"]}
    assert changed == set()
    for entry, old in zip(after["artefacts"], before["artefacts"], strict=True):
        assert (entry["sha256"] != old["sha256"]) == (entry["notebook"] == "01_figures.ipynb"), entry["path"]


def test_a_notebook_that_fails_keeps_its_previous_entries_and_is_named_until_it_runs_again(fake):
    listing, execution, run = fake
    assert run() == 0
    before = {a["path"]: a for a in json.loads(listing.read_text())["artefacts"]}
    execution.version = "v2"
    failed = listing.parent / "notebooks" / "01_figures.failed.ipynb"
    execution.raises = {"01_figures.ipynb": NotebookFailed(Path("01_figures.ipynb"), 2, "RuntimeError: x", failed)}
    assert run() == 1
    after = json.loads(listing.read_text())
    assert after["failed"] == [f"01_figures.ipynb failed in cell 2: RuntimeError: x (executed copy: {failed})"]
    assert set(before) == {a["path"] for a in after["artefacts"]}
    for entry in after["artefacts"]:
        assert (entry == before[entry["path"]]) == (entry["notebook"] == "01_figures.ipynb"), entry["path"]
    execution.raises = {}
    assert run(only=["01_figures"]) == 0
    assert json.loads(listing.read_text())["failed"] == []


@pytest.mark.parametrize("error", [KeyboardInterrupt(), OSError("disk full")])
def test_a_regenerate_that_stops_midway_leaves_the_listing_byte_identical(fake, error):
    listing, execution, run = fake
    assert run() == 0
    listing.write_bytes(listing.read_bytes().replace(b"{", b'{"note": "kept", ', 1))  # any bytes at all
    before = listing.read_bytes()
    execution.version = "v2"
    execution.raises = {"10_readings.ipynb": error}  # after 00 and 01 have rewritten their artefacts
    with pytest.raises(type(error)):
        run()
    assert listing.read_bytes() == before
    with pytest.raises(type(error)):
        run(only=["01_figures", "10_readings"])
    assert listing.read_bytes() == before
    assert not list(listing.parent.glob(".artefacts.json.*")), "no temporary file is left"


def test_a_damaged_listing_is_named_before_any_work(tmp_path, capsys):
    from replication.cli import main

    out = tmp_path / "out"
    out.mkdir()
    (out / "artefacts.json").write_text("{not json")
    argv = ["regenerate", "--profile", "smoke", "--output", str(tmp_path / "runs"), "--out", str(out)]
    assert main(argv) == 2
    assert f"{out / 'artefacts.json'} is damaged" in capsys.readouterr().err
    assert not (tmp_path / "runs").exists()  # nothing trained


def test_a_damaged_committed_listing_is_restored_by_git_not_deleted(tmp_path):
    """Issue 32: no message suggests deleting a tracked file."""
    import subprocess

    from replication.publish.regenerate import read_listing

    listing = tmp_path / "data" / "artefacts.json"
    listing.parent.mkdir()
    listing.write_text('{"artefacts": []}')
    subprocess.run(["git", "init", "--quiet", str(tmp_path)], check=True)
    subprocess.run(["git", "-C", str(tmp_path), "add", "data"], check=True)
    listing.write_text("{not json")
    with pytest.raises(ValueError, match="damaged") as damaged:
        read_listing(listing)
    assert str(damaged.value).endswith(f"restore it: git checkout -- {listing}") and "remove" not in str(damaged.value)
    subprocess.run(["git", "-C", str(tmp_path), "rm", "--quiet", "--cached", "--force", str(listing)], check=True)
    with pytest.raises(ValueError, match="it is not committed: remove it"):
        read_listing(listing)


def test_git_state_counts_code_changes_but_not_outputs_under_data(tmp_path):
    """A tuning search rewrites its committed database as it trains: that must not mark the code dirty."""
    import subprocess

    from replication.experiments.store import git_state

    def git(*args):
        subprocess.run(["git", *args], cwd=tmp_path, check=True, capture_output=True)

    assert git_state(tmp_path) == (None, None)
    git("init", "-q")
    (tmp_path / "data").mkdir()
    (tmp_path / "data" / "study.sqlite3").write_bytes(b"0")
    (tmp_path / "code.py").write_text("x = 1\n")
    git("add", ".")
    git("-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "init")
    commit, dirty = git_state(tmp_path)
    assert len(commit) == 40 and dirty is False
    (tmp_path / "data" / "study.sqlite3").write_bytes(b"1")
    (tmp_path / "new_untracked.py").write_text("")
    assert git_state(tmp_path) == (commit, False)
    (tmp_path / "code.py").write_text("x = 2\n")
    assert git_state(tmp_path) == (commit, True)


def test_every_notebook_declares_what_it_reads_and_a_bad_declaration_is_named(tmp_path):
    import json

    from replication.publish.notebooks import READS, notebook_paths, notebook_reads

    root = Path(__file__).resolve().parents[2] / "notebooks"
    reads = {p.name[:2]: notebook_reads(p) for p in notebook_paths(root)}
    assert reads["00"] == [] and reads["02"] == ["runs"] and reads["09"] == ["sensitivity"]
    assert reads["10"] == ["studies"] and reads["11"] == ["pilot"] and "tuning" in reads["12"]
    assert all(set(r) <= set(READS) for r in reads.values())
    bad = tmp_path / "99_bad.ipynb"
    notebook = json.loads((root / "00_table1_dh_model.ipynb").read_text())
    notebook["metadata"]["replication"] = {"reads": ["runs", "weather"]}
    bad.write_text(json.dumps(notebook))
    with pytest.raises(ValueError, match=r"99_bad.ipynb: its metadata replication.reads names \['weather'\]"):
        notebook_reads(bad)
