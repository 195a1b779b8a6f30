"""The paper's numbers shipped as data match its text, and our reading of its percentages reproduces them."""

import hashlib
import re
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from replication.analysis.paper import paper_fig11, paper_joint_table

DATA = Path(__file__).resolve().parents[2] / "data" / "paper"
PAPER = Path(__file__).resolve().parents[3] / "shared" / "paper" / "atrtd3-paper.txt"


def _number(text: str) -> float:
    mantissa, exponent = re.fullmatch(r"(-?[\d.]+)×10\^\{(-?\d+)\}", text).groups()
    return float(mantissa) * 10 ** int(exponent)


def _excerpt_lines() -> list[str]:
    return [line for line in (DATA / "excerpts.txt").read_text().splitlines() if not line.startswith("#")]


def test_tables_2_and_3_match_the_paper_text():
    rows = []
    table = None
    for line in _excerpt_lines():
        if line.startswith("Table 2."):
            table = 2
        elif line.startswith("Table 3."):
            table = 3
        elif table and line.split("\t")[0] in ("ATRTD3", "RTD3", "TD3", "DDPG"):
            name, *values = line.split("\t")
            for joint, (mean, var) in zip(
                ("base", "shoulder", "elbow"), zip(values[::2], values[1::2], strict=True), strict=True
            ):
                rows.append((table, table - 1, name.lower(), joint, _number(mean), _number(var)))
    parsed = pd.DataFrame(rows, columns=["table", "group", "algorithm", "joint", "mean", "variance"])
    shipped = pd.read_csv(DATA / "table2_3.csv")
    assert len(parsed) == 24
    pd.testing.assert_frame_equal(parsed, shipped, check_dtype=False)


def test_claims_match_the_paper_text():
    claims = pd.read_csv(DATA / "claims.csv")
    text = " ".join(_excerpt_lines())
    for row in claims.itertuples():
        assert row.statement in text, row.id
        assert f"{row.value:.2f}%" in row.statement.replace("−", "-")
    assert sorted(claims["value"]) == [-5.54, 15.90, 25.27, 49.89, 89.27]


def test_excerpt_is_verbatim_from_the_paper():
    if PAPER.exists():  # beside the repository (as in CI): each excerpt line is a line of the paper
        paper_lines = set(PAPER.read_text().splitlines())
        assert all(line in paper_lines for line in _excerpt_lines())
    # Either way, the excerpt is the one the tests above were written against.
    digest = hashlib.sha256((DATA / "excerpts.txt").read_bytes()).hexdigest()
    assert digest == (DATA / "excerpts.sha256").read_text().split()[0]


def test_our_reading_of_fig11_gives_the_papers_numbers_from_its_own_tables():
    # Skill level Σ|mean ω|, stability Σ var ω, improvement (x_other − x_ATRTD3)/|x_other|.
    fig11 = paper_fig11().set_index(["group", "versus"])
    assert fig11.loc[(2, "rtd3"), "skill_level"] == pytest.approx(25.27, abs=0.01)  # "more than 25.27%": the smallest
    assert fig11["skill_level"].min() == pytest.approx(25.27, abs=0.01)
    assert fig11.loc[(2, "ddpg"), "stability"] == pytest.approx(15.90, abs=0.01)
    assert fig11.loc[(2, "td3"), "stability"] == pytest.approx(-5.54, abs=0.01)
    others = fig11["stability"].drop((2, "td3"))
    assert others.min() == pytest.approx(15.90, abs=0.01)  # "more than 15.90%", TD3 in Group2 aside


def test_paper_joint_table_layout():
    table = paper_joint_table(1)
    assert list(table.index) == ["atrtd3", "rtd3", "td3", "ddpg"]
    assert table.loc["ddpg", "shoulder_mean"] == 2.52e-2 and table.loc["atrtd3", "elbow_variance"] == 2.83e-5
    assert np.all(table.filter(like="variance") > 0)
    with pytest.raises(ValueError, match="groups 1 and 2 only"):
        paper_joint_table(3)


def _value(literal: str) -> float:
    import ast

    value = ast.literal_eval(literal)
    return abs(float(value.imag or value.real)) if isinstance(value, complex) else abs(float(value))


def test_the_paper_numbers_live_only_in_the_claims_registry():
    """No module of the package and no notebook's code writes a number the paper claims: they read
    them from data/paper/claims.csv (replication.analysis.claims). Comments and prose may quote them."""
    import io
    import json
    import tokenize

    from replication.analysis.claims import claimed, claims_table

    root = Path(__file__).resolve().parents[2]
    numbers = {abs(float(v)) for v in claims_table()["value"]}
    assert {49.89, 89.27, 25.27, 15.90, 5.54} <= numbers and claimed("score_improvement") == 49.89
    sources = {p: p.read_text() for p in (root / "replication").rglob("*.py")}
    for path in (root / "notebooks").glob("[0-9]*.ipynb"):
        cells = json.loads(path.read_text())["cells"]
        sources[path] = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
    found = [
        f"{path.relative_to(root)}:{token.start[0]} {token.string}"
        for path, text in sources.items()
        for token in tokenize.generate_tokens(io.StringIO(text).readline)
        if token.type == tokenize.NUMBER and _value(token.string) in numbers
    ]
    assert not found, f"paper numbers outside the claims registry: {found}"
    with pytest.raises(ValueError, match="unknown claim 'nope'"):
        claimed("nope")
