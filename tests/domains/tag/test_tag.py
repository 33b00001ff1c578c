"""The tag domain: SARSOP's TagAvoid, the paper's rule, parameters, pictures."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import beliefplan
from beliefplan.errors import InvalidProblem
from domains.pomdp_file import read_model
from domains.tag import CELLS, make_tag

MODELS = Path(__file__).resolve().parents[3].parent / "shared" / "pomdp-models"
needs_models = pytest.mark.skipif(not MODELS.is_dir(), reason=f"the standard models are not in {MODELS}")


@needs_models
def test_the_tagavoid_variant_is_sarsops_tagavoid_pomdpx():
    d, f = make_tag(variant="tagavoid"), read_model(MODELS / "TagAvoid.pomdpx")
    A, B = d.sparse_arrays(), f.sparse_arrays()
    assert all(abs(x - y).max() <= 1e-15 for x, y in zip(A.T, B.T))
    assert all(abs(x - y).max() == 0.0 for x, y in zip(A.O, B.O))
    np.testing.assert_array_equal(A.C, B.C)
    np.testing.assert_allclose(A.start, B.start, rtol=0, atol=1e-15)
    np.testing.assert_array_equal(A.observed, B.observed)
    # the same cells in the same order: the file's names are S<r>v<v>rh<h>, T<t>v<v>th<h>
    assert [n.split(",")[0][3:].replace("rh", "h") for n in f.state_names[::30]] == [
        f"{v}h{h}" for v, h in CELLS]


def _opponent(m, robot: int, target: int, action: int = 0) -> dict[tuple[int, int] | str, float]:
    """Where the opponent goes from ``target`` when the robot is at ``robot`` (a plain read of T)."""
    row = m.sparse_arrays().T[action][robot * 30 + target]
    out: dict[tuple[int, int] | str, float] = {}
    for c, p in zip(row.indices, row.data):
        t2 = int(c) % 30
        key = "tagged" if t2 == 29 else CELLS[t2]
        out[key] = out.get(key, 0.0) + float(p)
    return out


def test_the_opponent_moves_away_as_the_paper_says():
    """0.4 along each axis away from the robot (0.2 each way when level), 0.2 stay, walls are stays."""
    m = make_tag()
    at = {c: i for i, c in enumerate(CELLS)}
    # robot (4, 0), opponent (4, 1): east 0.4; level in v: north 0.2, south a wall (stay 0.2); stay 0.2
    assert _opponent(m, at[(4, 0)], at[(4, 1)]) == pytest.approx({(4, 2): 0.4, (3, 1): 0.2, (4, 1): 0.4})
    # the same cell: every direction 0.2 (walls: stays)
    assert _opponent(m, at[(3, 6)], at[(3, 6)]) == pytest.approx(
        {(3, 7): 0.2, (3, 5): 0.2, (2, 6): 0.2, (4, 6): 0.2, (3, 6): 0.2})
    # in the room, robot below: north 0.4, level in h: east and west 0.2 each
    assert _opponent(m, at[(3, 6)], at[(1, 6)]) == pytest.approx(
        {(0, 6): 0.4, (1, 7): 0.2, (1, 5): 0.2, (1, 6): 0.2})
    # a failed tag: the paper's opponent moves, TagAvoid's waits
    tag = 4
    assert _opponent(m, at[(4, 0)], at[(4, 1)], tag) == _opponent(m, at[(4, 0)], at[(4, 1)], 0)
    assert _opponent(make_tag(variant="tagavoid"), at[(4, 0)], at[(4, 1)], tag) == {(4, 1): 1.0}
    # a tag in the same cell catches it
    assert _opponent(m, at[(4, 0)], at[(4, 0)], tag) == {"tagged": 1.0}


def test_rewards_and_what_is_seen():
    for variant, after in (("paper", 0.0), ("tagavoid", -1.0)):
        m = make_tag(variant=variant)
        A = m.sparse_arrays()
        R = -A.C
        assert R[0, 0 * 30 + 5] == -1.0 and R[4, 0 * 30 + 5] == -10.0 and R[4, 0] == 10.0
        assert R[0, 29] == after and R[4, 29] == 0.0  # once tagged
        O = A.O[0].toarray()  # noqa: E741 - after North: the robot's cell, or 'same' on the opponent's
        assert O[0 * 30 + 0].argmax() == 29 and O[0 * 30 + 3].argmax() == 0
        assert A.O[4].toarray()[0].argmax() == 0  # after a tag: the robot's cell, never 'same'
        assert m.observation_names[-1] == "same" and len(m.observation_names) == 30


def test_one_step_tag_value_by_hand():
    """Horizon 1 from the uniform start: tag gives 10 P(same) - 10 P(apart) = 10 (2/29 - 1) < -1: move."""
    plan = beliefplan.plan(make_tag(), horizon=1)
    assert plan.expected_reward == pytest.approx(-1.0, abs=1e-12)
    assert plan.first_action.name != "Tag"


def test_bad_parameters_are_refused_in_one_line():
    for kw, words in ((dict(variant="sarsop"), "variant must be one of paper, tagavoid"),
                      (dict(discount=0), "discount must be a finite number in (0, 1]"),
                      (dict(move_away=1.5), "move_away must be a finite number in [0, 1]")):
        with pytest.raises(InvalidProblem) as info:
            make_tag(**kw)
        assert str(info.value).startswith("tag: ") and words in str(info.value), str(info.value)


@pytest.mark.slow
def test_the_map_picture(tmp_path):
    p = make_tag()
    out = tmp_path / "tag.png"
    p.plot_plan(beliefplan.plan(p, horizon=2), str(out))
    assert out.stat().st_size > 10_000


def test_the_command_line_plans_and_draws_tag(tmp_path, capsys):
    from beliefplan.cli import main

    out = tmp_path / "tag.png"
    assert main(["plan", "tag", "--param", "variant=tagavoid", "--horizon", "1", "--plot", str(out)]) == 0
    assert out.exists() and "picture written" in capsys.readouterr().out
    assert main(["plan", "tag", "--param", "variant=sarsop"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "tag: variant must be one of" in err
