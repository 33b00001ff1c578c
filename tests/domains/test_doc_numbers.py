"""The docs' numbers about the two-box first view are the ones the code computes."""

from __future__ import annotations

import shutil

import pytest

from domains.two_box import doc_numbers
from domains.two_box.doc_numbers import BLOCKS, DOCS, rewrite, stale_blocks


@pytest.fixture(scope="module")
def rendered():
    return doc_numbers.render_blocks()  # one make_two_box(), about 1.5 s


@pytest.mark.parametrize("block", BLOCKS, ids=lambda b: b.name)
def test_generated_block_is_current(block, rendered):
    text = (DOCS / block.doc).read_text(encoding="utf-8")
    found = doc_numbers._found(text, block.name)
    assert found is not None, f"docs/{block.doc} has no markers for the generated block {block.name!r}"
    assert found == rendered[block.name], (
        f"docs/{block.doc}: generated block {block.name!r} is stale; run "
        f"`python -m domains.two_box.doc_numbers`. The code gives:\n{rendered[block.name]}"
    )


def test_check_names_a_stale_block_and_rewrite_fixes_only_it(tmp_path, rendered, capsys, monkeypatch):
    for b in {b.doc for b in BLOCKS}:
        shutil.copy(DOCS / b, tmp_path / b)
    doc = tmp_path / "two-box.md"
    before = doc.read_text(encoding="utf-8")
    assert "R1 | 51.15" in before
    doc.write_text(before.replace("R1 | 51.15", "R1 | 51.14"), encoding="utf-8")
    stale = stale_blocks(tmp_path, rendered)
    assert [s.name for s in stale] == ["first-view-hypotheses"]

    monkeypatch.setattr(doc_numbers, "render_blocks", lambda problem=None: rendered)
    assert doc_numbers.main(["--check", "--docs", str(tmp_path)]) == 1
    err = capsys.readouterr().err
    assert "'first-view-hypotheses' is stale" in err and rendered["first-view-hypotheses"] in err

    assert [s.name for s in rewrite(tmp_path, rendered)] == ["first-view-hypotheses"]
    assert doc.read_text(encoding="utf-8") == before  # the prose outside the block untouched
    assert doc_numbers.main(["--check", "--docs", str(tmp_path)]) == 0


def test_missing_markers_are_named_and_nothing_is_written(tmp_path, rendered):
    for b in {b.doc for b in BLOCKS}:
        shutil.copy(DOCS / b, tmp_path / b)
    doc = tmp_path / "two-box.md"
    text = doc.read_text(encoding="utf-8").replace("<!-- end generated: viewpoint-exclusions -->", "")
    text = text.replace("R1 | 51.15", "R1 | 51.14")
    doc.write_text(text, encoding="utf-8")
    with pytest.raises(KeyError, match="two-box.md: viewpoint-exclusions"):
        rewrite(tmp_path, rendered)
    assert doc.read_text(encoding="utf-8") == text
