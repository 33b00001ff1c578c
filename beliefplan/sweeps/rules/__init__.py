"""Planning rules: from a situation's parameters to the pattern of its optimal plan.

Miura & Shirai end with the plan "to classify calculated plans for many
situations into patterns to generate planning rules".  A sweep plans many
situations (one row each, :mod:`beliefplan.sweeps.run`); each optimal plan
has a pattern (:func:`~beliefplan.sweeps.patterns.pattern`).  This package

* lists the patterns with their counts and one example situation each
  (:func:`pattern_counts`, :mod:`.situations`);
* fits a shallow decision tree from the situations' numeric parameters to
  their pattern (:func:`fit_rules`, scikit-learn's ``DecisionTreeClassifier``),
  whose rules read as text (``export_text``) and whose tree is kept in our own
  small JSON form (:mod:`.tree`), so that applying a rule needs neither
  scikit-learn nor a pickle;
* turns a rule into a plan: the plan of the training situation of the
  predicted pattern nearest in normalized parameter space
  (:meth:`Rules.plan_for`, :mod:`.ruleset`, which also reads and writes the
  rules file);
* measures what following the rule costs on held-out situations, exactly: the
  *regret* of a situation is the expected cost of the rule's plan there
  (:func:`beliefplan.evaluate`) less the situation's own optimum
  (:func:`regret`, :mod:`.regret`).

A rule is useful where it is cheaper than planning: :attr:`Rules.timing`
holds the time of a lookup (predict and choose the plan) beside the planning
times of the same situations (:mod:`.fit`, with the report :func:`summary_text`).
"""

from __future__ import annotations

from .fit import KEEP_PER_PATTERN, fit_rules, summary_text
from .regret import REGRET_TOL, RegretRow, RegretSummary, regret
from .ruleset import FORMAT, VERSION, Rules
from .situations import PatternCount, ok_rows, pattern_counts, read_sweep

__all__ = ["PatternCount", "Rules", "RegretRow", "RegretSummary", "pattern_counts", "fit_rules", "regret",
           "ok_rows", "read_sweep", "summary_text", "FORMAT", "VERSION", "KEEP_PER_PATTERN", "REGRET_TOL"]
