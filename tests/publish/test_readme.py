"""The README's results tables equal the data (issue 11): they are written by ``replicate readme``."""

import re
import shutil
from pathlib import Path

import pandas as pd
import pytest

from replication.cli import main
from replication.publish.readme import TABLES, render_readme

REPO = Path(__file__).resolve().parents[2]


def test_every_results_table_of_the_readme_and_the_docs_equals_the_data():
    readme, results, pilot = ((REPO / p).read_text() for p in ("README.md", "docs/results.md", "docs/pilot.md"))
    for text, names in (
        (readme, ("answer",)),
        (results, ("claims-quick", "claims-paper")),
        (pilot, ("held-out-words",)),
    ):
        for name in names:
            assert f"<!-- results:{name} -->" in text and f"<!-- /results:{name} -->" in text
    for page in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        assert render_readme(page.read_text(), REPO) == page.read_text(), f"{page.name} is stale: run replicate readme"


def test_the_readme_is_one_screen_and_points_at_nothing_outside_the_repository():
    text = (REPO / "README.md").read_text()
    assert len(text.splitlines()) <= 150
    assert "REPLICATION_SPEC" not in text and "../" not in text
    for link in re.findall(r"\]\(([^)#]+)\)", text):
        assert link.startswith("https://") or (REPO / link).exists(), link


def test_a_changed_number_in_the_data_changes_the_readme(tmp_path):
    source = TABLES["claims-quick"][0]
    (tmp_path / source).parent.mkdir(parents=True)
    claims = pd.read_csv(REPO / source)
    claims.loc[0, "reproduced (%)"] = 12345.6
    claims.to_csv(tmp_path / source, index=False)
    text = "<!-- results:claims-quick -->\n<!-- /results:claims-quick -->\n"
    assert "12345.6%" in render_readme(text, tmp_path)


def test_readme_check_reports_a_stale_table(tmp_path, capsys):
    for source, _ in TABLES.values():
        if (REPO / source).is_file():  # the provenance block reads a folder, not a file
            (tmp_path / source).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy(REPO / source, tmp_path / source)
    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- results:claims-quick -->\n| stale |\n<!-- /results:claims-quick -->\n")
    assert main(["readme", "--readme", str(readme), "--check"]) == 1
    assert "differ from the data" in capsys.readouterr().err
    assert main(["readme", "--readme", str(readme)]) == 0
    assert main(["readme", "--readme", str(readme), "--check"]) == 0
    assert "| stale |" not in readme.read_text() and readme.read_text().startswith("intro\n")


def test_a_block_whose_table_is_not_exported_yet_is_named_with_what_to_run(tmp_path):
    text = "# R\n\n<!-- results:tuning -->\n<!-- /results:tuning -->\n"
    with pytest.raises(ValueError, match=r"results:tuning reads .*tuning_budget.csv, which does not exist"):
        render_readme(text, tmp_path)


def test_the_provenance_table_counts_dirty_runs_and_sessions_at_lost_commits(tmp_path):
    import json
    import subprocess

    from replication.publish.readme import TABLES

    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    subprocess.run([*git, "commit", "-q", "--allow-empty", "-m", "x"], cwd=tmp_path, check=True)
    head = subprocess.run(["git", "rev-parse", "HEAD"], cwd=tmp_path, capture_output=True, text=True).stdout.strip()
    sessions = {
        "a/g1/td3": [{"git_commit": head, "git_dirty": True}, {"git_commit": "0" * 40, "git_dirty": False}],
        "a/g2/td3": [{"git_commit": head, "git_dirty": False}],
        "b/g1/td3": [{"git_commit": "0" * 40, "git_dirty": False}],
    }
    for run, listed in sessions.items():
        (tmp_path / run).parent.mkdir(parents=True, exist_ok=True)
        (tmp_path / f"{run}.manifest.json").write_text(json.dumps({"sessions": listed}))
    rows = TABLES["provenance"][1](tmp_path).splitlines()[2:]
    assert rows == ["| `data/a` | 2 | 1 | 1 |", "| `data/b` | 1 | 0 | 1 |"]


def test_local_runs_beside_the_committed_ones_change_no_table(tmp_path):
    """A run trained locally (say, ``replicate grid --profile smoke`` into an ignored folder) is not
    committed data: the provenance and reproducibility tables count only the manifests git tracks."""
    import json
    import subprocess

    from replication.publish.readme import TABLES, committed_manifests

    git = ["git", "-c", "user.name=t", "-c", "user.email=t@t"]
    subprocess.run(["git", "init", "-q", str(tmp_path)], check=True)
    manifest = {"sessions": [], "config": {"kernels": "portable"}, "cpu": {}}
    for run in ("runs/quick/group1/td3", "runs/smoke/group1/td3"):
        (tmp_path / run).parent.mkdir(parents=True)
        (tmp_path / f"{run}.manifest.json").write_text(json.dumps(manifest))
    subprocess.run([*git, "add", "runs/quick"], cwd=tmp_path, check=True)
    subprocess.run([*git, "commit", "-q", "-m", "x"], cwd=tmp_path, check=True)
    assert committed_manifests(tmp_path) == [tmp_path / "runs/quick/group1/td3.manifest.json"]
    provenance = TABLES["provenance"][1](tmp_path)
    assert "| `data/runs` | 1 | 0 | 0 |" in provenance
    reproducibility = TABLES["reproducibility"][1](tmp_path)
    assert "`data/runs/quick`" in reproducibility and "smoke" not in reproducibility


def _fake_atrtd3_run(
    folder: Path, success: list[int], norms: tuple[float, float] | None, sessions: int = 1, agent: dict | None = None
) -> None:
    """A fake ATRTD3 run in ``folder``: its compact episode log (Case 1 where ``success``), an
    evaluation log, a manifest of ``sessions`` sessions and the ``agent`` settings and, with
    ``norms``, a diagnostics log whose plastic norm goes from the first to the second."""
    import json
    import lzma

    from replication.experiments.runs import log_columns

    folder.mkdir(parents=True, exist_ok=True)
    columns = log_columns("compact")
    rows = [",".join(columns)]
    for e, s in enumerate(success, start=1):
        values = {"episode": e, "steps": 20, "outcome": 1 if s else 3}
        rows.append(",".join(str(values.get(c, 0)) for c in columns))
    (folder / "atrtd3.csv.xz").write_bytes(lzma.compress(("\n".join(rows) + "\n").encode()))
    (folder / "atrtd3.eval.csv.xz").write_bytes(lzma.compress(b"episode,success\n500,0.5\n"))
    manifest = {
        "status": "complete",
        "sessions": [{"from_episode": 1 + 100 * i} for i in range(sessions)],
        "config": {"agent": agent or {}},
    }
    (folder / "atrtd3.manifest.json").write_text(json.dumps(manifest))
    if norms:
        header = "update,plastic_norm,q_abs_max,saturation,tetanic_changed,amnesia_changed,rebirths"
        diagnostics = f"{header}\n500,{norms[0]},1.5,0,1,2,0\n1000,{norms[1]},2.25,0.5,1234,56,3\n"
        (folder / "atrtd3.diagnostics.csv.xz").write_bytes(lzma.compress(diagnostics.encode()))


def test_the_diagnosis_table_marks_collapses_and_reads_each_arm_that_is_complete(tmp_path):
    """A fake diagnosis: the full arm collapses on seed 301 (700 episodes, best window 1.0, last 0.0),
    the no_tetanic arm does not; the other two arms are not trained and are named as such."""
    from replication.experiments.diagnosis import DIAGNOSIS_SEEDS
    from replication.publish.readme import _diagnosis

    for seed in (*DIAGNOSIS_SEEDS["collapsed"], *DIAGNOSIS_SEEDS["kept"]):
        collapsed = seed == 301
        full = [1] * 500 + [0] * 200 if collapsed else [1, 0] * 350
        _fake_atrtd3_run(tmp_path / "full" / "study" / f"group{seed}", full, (8.0, 20000.0 if collapsed else 100.0))
        _fake_atrtd3_run(tmp_path / "no_tetanic" / "study" / f"group{seed}", [1, 0] * 350, (8.0, 7.5))
    table = _diagnosis(tmp_path)
    shares, norms = table.split("Plastic layer's weight norm at the end:")
    assert "| seed (in the study) | `full` | `no_tetanic` |" in shares
    assert "| 301 (collapsed) | 0.00 (collapsed) | 0.50 |" in shares and "| 305 (kept) | 0.50 | 0.50 |" in shares
    assert "| 301 (collapsed) | 20,000 | 8 |" in norms and "| 305 (kept) | 100 | 8 |" in norms
    assert "At the first record every arm's norm is 8.0–8.0." in table
    assert "Not yet trained in full: `no_amnesia`, `no_rebirth`." in table


def test_the_third_diagnosis_compares_each_retrained_run_with_the_study_s_byte_for_byte(tmp_path):
    """The deciding study's diagnosis block: nothing trained says how to train it; then per seed the
    norms and counts of its diagnostics log, whether its logs are the study's run's (seed 437 the same
    episodes, 438 one episode flipped, 439 not in the study yet), the study's resumed run named, the
    seed not yet retrained named, and the first study's 64-64 range beside."""
    from replication.experiments.diagnosis import DIAGNOSES
    from replication.publish.readme import _diagnosis_third

    data = tmp_path / "data"
    (data / "confirmatory_third").mkdir(parents=True)
    shutil.copy(REPO / "data/confirmatory_third/preregistration.yaml", data / "confirmatory_third")
    root = data / "diagnosis_third"
    waiting = "Not trained yet: once the deciding study's ATRTD3 runs of seeds 437, 438, 439, 440 are complete"
    assert waiting in _diagnosis_third(root)
    episodes = [1, 0] * 350
    study = data / "confirmatory_third" / "comparison" / "study"
    for seed in (437, 438, 439, 440):
        _fake_atrtd3_run(study / f"group{seed}", [0, 0, *episodes[2:]] if seed == 438 else episodes, None, sessions=2)
    ready = "Not trained yet: the deciding study's ATRTD3 runs of seeds 437, 438, 439, 440 are complete, and"
    assert ready in _diagnosis_third(root)
    _fake_atrtd3_run(study / "group438", [0, 0, *episodes[2:]], None)  # not resumed
    shutil.rmtree(study / "group439")
    wide = {"hidden_sizes": [256, 256], "actor_lr": 0.0003, "tau": 0.005}
    for seed in (437, 438, 439):
        _fake_atrtd3_run(root / "full" / "study" / f"group{seed}", episodes, (9.0, 4321.5), agent=wide)
    narrow = {"hidden_sizes": [64, 64], "actor_lr": 0.0026, "tau": 0.005}
    for seed in DIAGNOSES["first"].groups:
        _fake_atrtd3_run(
            data / "diagnosis" / "full" / "study" / f"group{seed}", episodes, (8.0, 20000.0 + seed), agent=narrow
        )
    table = _diagnosis_third(root)
    counts = "| 9.0 → 4,321.5 | 2.25 | 0.50 | 1,234 | 56 | 3 |"
    assert f"| 437 | 0.50 {counts} yes (the study's run resumed once, this one in one go) |" in table
    assert f"| 438 | 0.50 {counts} **no** |" in table
    assert f"| 439 | 0.50 {counts} the study's run is not in yet |" in table
    assert "Not yet retrained: seed 440." in table
    assert "went from 8.0–8.0 at the first record to 20,301–20,325 at the end" in table
    assert "on `td3_256_scaled`, from 9.0–9.0 to 4,321.5–4,321.5" in table
    growth = "the growth is the fair comparison: ×480.2–×480.2 per seed here, against ×2,538–×2,541 at 64-64"
    assert f"{growth}: every seed here grew less than the least-grown seed there." in table
    assert "not what width alone does: `actor_lr` 0.0026 there, 0.0003 here." in table  # tau the same, widths said
    for norms, said in (((9.0, 90000.0), "grew more than the most-grown seed there"), ((8.0, 20310.0), "overlap")):
        for seed in (437, 438, 439):
            _fake_atrtd3_run(root / "full" / "study" / f"group{seed}", episodes, norms, agent=wide | {"tau": None})
        assert said in _diagnosis_third(root)
    assert "`tau` 0.005 there, unset here" in _diagnosis_third(root)


def test_no_page_shows_an_estimate_outside_its_own_interval():
    """A cell "x [a, b]" (a value and its 95% interval) on a docs page or the README has a ≤ x ≤ b."""
    cell = re.compile(r"(?<![\w.])([+\-−]?\d[\d,]*\.?\d*) \[([+\-−]?\d[\d,]*\.?\d*), ([+\-−]?\d[\d,]*\.?\d*)\]")

    def number(text: str) -> float:
        return float(text.replace("−", "-").replace(",", ""))

    checked = 0
    for page in [REPO / "README.md", *sorted((REPO / "docs").glob("*.md"))]:
        for value, low, high in cell.findall(page.read_text()):
            checked += 1
            assert number(low) <= number(value) <= number(high), f"{page.name}: {value} [{low}, {high}]"
    assert checked > 100


def test_a_sequential_plan_renders_its_looks_its_power_both_ways_its_sensitivity_and_its_dropped_control(
    sequential_plan,
):
    from replication.publish.readme import _plan_table

    row = {
        "late_success": {"superiority": 0.9, "equivalence": 0.81},
        "positive_control": {"at_margin": 0.92, "at_none": 0.9},
    }
    basis = "the compared arm resampled from its own held-out seeds"
    power = {"simulations": 20000, "sensitivity": {"atrtd3_spread": {"basis": basis, "table": {28: row}}}}
    text = _plan_table(sequential_plan(lambda plan: {"power": {**plan["power"], **power}}), [])
    lines = text.splitlines()
    assert (
        "| looks | at 14, 21, 28 seeds per arm; lan-demets-obrien-fleming spending of α 0.0125 per primary |" in lines
    )
    assert (
        "| power | late success superiority 0.91, equivalence 0.83; early success superiority 0.93, equivalence 0.85; "
        "all superiority 0.87, equivalence 0.74 at 28 seeds (target 0.8;" in text
    )
    assert (
        "| power, sensitivity: atrtd3 spread | late success superiority 0.90, equivalence 0.81; positive control at "
        "margin 0.92, at none 0.90 at 28 seeds (the compared arm resampled from its own held-out seeds) |" in lines
    )
    assert "| negative control | dropped: it passed in both earlier studies |" in lines
