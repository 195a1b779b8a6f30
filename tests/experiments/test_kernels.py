"""The float-kernel modes (replication.experiments.kernels): a run field, fixed per process, and the
portable mode's bytes the same under every knob this machine allows and on whatever CPU runs the
suite (the golden digests, committed with the CPU that made them).

A process computes in one kernel mode, so everything that trains here trains in processes of its own.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace
from pathlib import Path

import pytest

from replication.experiments.grid import run_grid
from replication.experiments.kernels import KERNEL_KNOBS, PORTABLE
from replication.experiments.profiles import PROFILES, resolve_config
from replication.experiments.runs import RunConfig, RunSpec, config_hash, read_log
from replication.experiments.verify import GOLDEN_CONFIG, GOLDEN_PATH, committed_runs, compare_golden, golden_digests

REPO = Path(__file__).resolve().parents[2]

pytestmark = pytest.mark.skipif(
    " avx2" not in Path("/proc/cpuinfo").read_text(), reason="the portable kernels need an x86-64 CPU with AVX2"
)


def _python(code: str, env: dict[str, str] | None = None) -> str:
    """Run ``code`` in a fresh interpreter (its own kernels) under ``env`` over a knob-free environment."""
    base = {k: v for k, v in os.environ.items() if k not in KERNEL_KNOBS}
    out = subprocess.run(
        [sys.executable, "-c", code], env=base | (env or {}), capture_output=True, text=True, timeout=300, cwd=REPO
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


def test_kernels_is_a_run_field_that_keeps_the_committed_hashes():
    native = resolve_config("quick", {"kernels": "native"})
    assert PROFILES["quick"].kernels == "portable" and native.kernels == "native"
    assert config_hash(native) != config_hash(PROFILES["quick"])
    # every committed run's manifest config, rebuilt, gives the hash that manifest records
    # (committed_runs checks it): the native ones of before the field, the portable quick grid
    assert {run.spec.config.kernels for run in committed_runs(REPO / "data/sensitivity")} == {"native"}
    assert {run.spec.config.kernels for run in committed_runs(REPO / "data/runs/quick")} == {"portable"}


def test_an_unknown_kernel_mode_is_refused_naming_it():
    with pytest.raises(ValueError, match=r"kernels must be one of \['native', 'portable'\], got 'fast'"):
        RunConfig(episodes=1, kernels="fast")
    with pytest.raises(ValueError, match="'fast'"):
        resolve_config("quick", {"kernels": "fast"})


def test_use_kernels_pins_both_libraries_and_gives_the_environment_back():
    code = (
        "import json, os; from replication.experiments.kernels import use_kernels, KernelModeError\n"
        "state = use_kernels('portable'); env = {k: os.environ.get(k) for k in ('MKL_CBWR', 'ATEN_CPU_CAPABILITY')}\n"
        "try:\n    use_kernels('native'); refused = ''\nexcept KernelModeError as err:\n    refused = str(err)\n"
        "print(json.dumps([state, env, refused]))"
    )
    state, env, refused = json.loads(_python(code, {"MKL_CBWR": "AUTO"}))  # the user's setting is overridden
    assert state == {"aten": "AVX2", "mkl_cbwr": "COMPATIBLE"}
    assert env == {"MKL_CBWR": "AUTO", "ATEN_CPU_CAPABILITY": None}  # as it was, for the processes it starts
    assert "already trained in the portable kernel mode" in refused


def test_a_process_whose_kernels_are_chosen_is_refused_the_portable_mode():
    code = (
        "import torch; torch.ones(64, 64) @ torch.ones(64, 64)  # MKL chooses its branch here\n"
        "from replication.experiments.kernels import use_kernels, KernelModeError\n"
        "try:\n    use_kernels('portable'); print('trained')\nexcept KernelModeError as err:\n    print(err)"
    )
    message = _python(code)
    assert "needs ATen AVX2 and MKL branch COMPATIBLE" in message
    assert "MKL branch OFF" in message and "chose its kernels before the mode could pin them" in message


_DIGEST = (
    "import sys, tempfile; from dataclasses import replace; from pathlib import Path\n"
    "from replication.experiments.batch import train_batch\n"
    "from replication.experiments.runs import RunSpec\n"
    "from replication.experiments.verify import GOLDEN_CONFIG, run_digest\n"
    "config = replace(GOLDEN_CONFIG, kernels=sys.argv[1], episodes=18)  # 60 updates: enough to differ\n"
    "spec = RunSpec('kernels', 1, 'td3', config, Path(tempfile.mkdtemp()))\n"
    "train_batch([spec]); print(run_digest(spec))"
)


def _digest(mode: str, knobs: dict[str, str]) -> str:
    base = {k: v for k, v in os.environ.items() if k not in KERNEL_KNOBS}
    command = [sys.executable, "-c", _DIGEST, mode]
    out = subprocess.run(command, env=base | knobs, capture_output=True, text=True, timeout=300, cwd=REPO)
    assert out.returncode == 0, out.stderr
    return out.stdout.strip().splitlines()[-1]


def _knob_sets() -> list[dict[str, str]]:
    """Every value of each knob that this machine allows, in a few combinations (each value at least once)."""
    flags = Path("/proc/cpuinfo").read_text()
    sets = [
        {"ATEN_CPU_CAPABILITY": "default", "MKL_ENABLE_INSTRUCTIONS": "SSE4_2"},
        {"ATEN_CPU_CAPABILITY": "avx2", "MKL_CBWR": "AUTO"},
        {"MKL_CBWR": "AVX2", "MKL_ENABLE_INSTRUCTIONS": "AVX2"},
        {"MKL_CBWR": "COMPATIBLE,STRICT"},
    ]
    if " avx512f" in flags:
        sets.append({"ATEN_CPU_CAPABILITY": "avx512", "MKL_ENABLE_INSTRUCTIONS": "AVX512"})
    return sets


@pytest.mark.slow
def test_a_portable_run_gives_the_same_bytes_under_every_knob_this_machine_allows():
    """(a) of issue 33. The native mode under the same knobs shows that each library's knob changes the
    bytes there: the portable mode's agreement is its pinning, not a run too short to differ."""
    knobs = _knob_sets()
    jobs = [("portable", {})] + [("portable", k) for k in knobs]
    jobs += [("native", {}), ("native", {"ATEN_CPU_CAPABILITY": "default"}), ("native", {"MKL_CBWR": "COMPATIBLE"})]
    with ThreadPoolExecutor(max_workers=2) as pool:  # each a process of its own
        digests = list(pool.map(lambda job: _digest(*job), jobs))
    portable, native = digests[: 1 + len(knobs)], digests[1 + len(knobs) :]
    assert len(set(portable)) == 1, dict(zip(map(str, jobs), digests, strict=True))
    assert len(set(native)) == 3, "each library's knob changes a native run's bytes on this machine"
    assert portable[0] not in native[:2]  # the portable mode is a pinning, not this machine's native kernels


@pytest.mark.slow
def test_the_golden_digests_are_the_committed_ones_on_this_cpu(tmp_path):
    """(b) of issue 33: short portable runs of the four algorithms, whose digests were committed with
    the CPU that made them. On another kind of CPU this is the cross-CPU proof; a failure names both."""
    golden = golden_digests(tmp_path, lambda specs: run_grid(specs, jobs=2, show_progress=False))
    lines, same = compare_golden(REPO / GOLDEN_PATH, golden)
    assert same, "\n".join(lines)
    assert len(set(golden["digests"].values())) == 4  # each algorithm's difference shows within the golden run
    assert golden["cpu"]["mkl_cbwr"] == PORTABLE["MKL_CBWR"]
    rebirths = {a: read_log(tmp_path / f"golden/group1/{a}.csv")["rebirths"].sum() for a in ("rtd3", "atrtd3")}
    assert min(rebirths.values()) > 0, rebirths


@pytest.mark.slow
def test_a_grid_of_both_modes_trains_each_batch_in_its_own_kernels(tmp_path, monkeypatch):
    for knob in KERNEL_KNOBS:  # the workers inherit this process's environment: the machine's own kernels
        monkeypatch.delenv(knob, raising=False)
    smoke = PROFILES["smoke"]
    specs = [
        RunSpec("smoke", 1, "td3", replace(smoke, kernels=mode), tmp_path / mode) for mode in ("native", "portable")
    ]
    results = run_grid(specs, jobs=1, show_progress=False)  # one worker process, a fresh one per batch
    assert set(results.values()) == {"trained"}
    recorded = {
        spec.config.kernels: json.loads(spec.path(".manifest.json").read_text())["cpu"]["mkl_cbwr"] for spec in specs
    }
    assert recorded == {"native": "OFF", "portable": PORTABLE["MKL_CBWR"]}
    assert GOLDEN_CONFIG.kernels == "portable"


def test_every_study_command_takes_set_last_and_applies_it_to_every_run():
    from replication.cli import build_parser
    from replication.experiments.profiles import with_overrides
    from replication.experiments.readings import sensitivity_specs

    specs = sensitivity_specs([1])
    portable = with_overrides(specs, {"kernels": "portable"})
    assert [s.config for s in portable] == [replace(s.config, kernels="portable") for s in specs]
    assert with_overrides(specs, {}) == specs
    with pytest.raises(ValueError, match="unknown field kernel"):
        with_overrides(specs, {"kernel": "portable"})
    for command in (["sensitivity"], ["study"], ["pilot"], ["diagnose"]):
        assert build_parser().parse_args([*command, "--set", "kernels=portable"]).set == {"kernels": "portable"}
