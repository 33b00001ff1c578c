"""The docs' numbers about the two-box domain are the ones the code computes."""

from __future__ import annotations

import shutil

import pytest

from benchmarks.studies.two_box import doc_numbers
from benchmarks.studies.two_box.doc_numbers import BLOCKS, DOCS, rewrite, stale_blocks

FAST = [b for b in BLOCKS if not b.slow]
SLOW = [b for b in BLOCKS if b.slow]


@pytest.fixture(scope="module")
def rendered(two_box):
    return doc_numbers.render_blocks(two_box, slow=False)  # make_two_box()'s, and one plan


def _copy_docs(tmp_path):
    """The docs (and the README) under ``tmp_path/docs`` and ``tmp_path``, as in the checkout."""
    docs = tmp_path / "docs"
    docs.mkdir()
    for b in {b.doc for b in BLOCKS}:
        (docs / b).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy(DOCS / b, docs / b)
    return docs


def _check_current(block, rendered):
    text = (DOCS / block.doc).read_text(encoding="utf-8")
    found = doc_numbers._found(text, block.name)
    assert found is not None, f"docs/{block.doc} has no markers for the generated block {block.name!r}"
    assert found == rendered[block.name], (
        f"docs/{block.doc}: generated block {block.name!r} is stale; run "
        f"`python -m benchmarks.studies.two_box.doc_numbers`. The code gives:\n{rendered[block.name]}"
    )


@pytest.mark.parametrize("block", FAST, ids=lambda b: f"{b.doc}:{b.name}")
def test_generated_block_is_current(block, rendered):
    _check_current(block, rendered)


@pytest.mark.slow
@pytest.mark.parametrize("block", SLOW, ids=lambda b: f"{b.doc}:{b.name}")
def test_slow_generated_block_is_current(block, two_box):
    _check_current(block, {block.name: block.render(two_box).strip()})  # this block only


def test_the_default_plan_block_is_what_the_cli_prints(rendered, two_box_runs):
    out = two_box_runs["text"]  # beliefplan plan two-box
    assert rendered["default-plan"].strip("`\n") in out
    assert {b.doc for b in BLOCKS if b.name == "default-plan"} == {"../README.md", "plans.md", "two-box.md"}


def test_check_names_a_stale_block_and_rewrite_fixes_only_it(tmp_path, rendered, capsys):
    docs = _copy_docs(tmp_path)
    doc = docs / "two-box.md"
    before = doc.read_text(encoding="utf-8")
    assert "R1 | 51.15" in before
    doc.write_text(before.replace("R1 | 51.15", "R1 | 51.14"), encoding="utf-8")
    stale = stale_blocks(docs, rendered)
    assert [s.name for s in stale] == ["first-view-hypotheses"]

    readme = tmp_path / "README.md"
    readme_before = readme.read_text(encoding="utf-8")
    readme.write_text(readme_before.replace("plan for two-box: expected cost", "plan for two-box: cost"),
                      encoding="utf-8")
    assert [(s.doc, s.name) for s in stale_blocks(docs, rendered)] == [
        ("../README.md", "default-plan"), ("two-box.md", "first-view-hypotheses")]

    assert sorted(s.name for s in rewrite(docs, rendered)) == ["default-plan", "first-view-hypotheses"]
    assert doc.read_text(encoding="utf-8") == before  # the prose outside the block untouched
    assert readme.read_text(encoding="utf-8") == readme_before
    assert stale_blocks(docs, rendered) == []


def test_the_cli_checks_and_rewrites(tmp_path, rendered, capsys, monkeypatch):
    docs = _copy_docs(tmp_path)
    doc = docs / "two-box.md"
    doc.write_text(doc.read_text(encoding="utf-8").replace("R1 | 51.15", "R1 | 51.14"), encoding="utf-8")
    monkeypatch.setattr(doc_numbers, "render_blocks", lambda problem=None, slow=True: rendered)
    assert doc_numbers.main(["--check", "--fast", "--docs", str(docs)]) == 1
    err = capsys.readouterr().err
    assert "'first-view-hypotheses' is stale" in err and rendered["first-view-hypotheses"] in err
    assert doc_numbers.main(["--fast", "--docs", str(docs)]) == 0
    assert "rewrote two-box.md: first-view-hypotheses" in capsys.readouterr().out
    assert doc_numbers.main(["--check", "--fast", "--docs", str(docs)]) == 0


def test_missing_markers_are_named_and_nothing_is_written(tmp_path, rendered):
    docs = _copy_docs(tmp_path)
    doc = docs / "two-box.md"
    text = doc.read_text(encoding="utf-8").replace("<!-- end generated: viewpoint-exclusions -->", "")
    text = text.replace("R1 | 51.15", "R1 | 51.14")
    doc.write_text(text, encoding="utf-8")
    with pytest.raises(KeyError, match="two-box.md: viewpoint-exclusions"):
        rewrite(docs, rendered)
    assert doc.read_text(encoding="utf-8") == text
