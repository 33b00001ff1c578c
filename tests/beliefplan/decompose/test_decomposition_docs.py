"""docs/decomposition.md and docs/gap-field.md: their code runs and their quoted figures hold."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

import beliefplan

DOCS = Path(__file__).resolve().parents[3] / "docs"


def test_the_decomposition_page_runs(capsys):
    text = (DOCS / "decomposition.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    for block in blocks:
        exec(compile(block, "docs/decomposition.md", "exec"), {"__name__": "decomposition"})
    assert "plan for" not in capsys.readouterr().err


def test_the_gap_field_page_quotes_its_messages():
    text = " ".join((DOCS / "gap-field.md").read_text(encoding="utf-8").split())
    with pytest.raises(beliefplan.InvalidProblem) as info:
        beliefplan.make("gap-field", layout="delaunay", nodes=12, gaps=40)
    assert str(info.value).split(" without")[0] in text
    with pytest.raises(beliefplan.InvalidProblem) as info:
        beliefplan.make("gap-field", delta=0.7)
    assert str(info.value) in text


@pytest.mark.slow
def test_the_gap_field_page_quotes_the_two_box_case():
    text = (DOCS / "gap-field.md").read_text(encoding="utf-8")
    field = beliefplan.make("gap-field", layout="two-box", belief="mixture", looks=1, robot_width=0.598)
    cost = beliefplan.plan(field, horizon=field.default_horizon).expected_cost
    assert f"{cost:.5f}" in text
