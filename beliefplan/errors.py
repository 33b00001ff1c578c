"""Exceptions raised by beliefplan.

Every error the library raises on purpose derives from :class:`BeliefPlanError`,
so a caller (and the CLI) can catch them all in one place.  Each subclass also
derives from the built-in exception a Python user would expect (``ValueError``
for bad values, ``KeyError`` for unknown names), so ordinary ``except`` clauses
keep working.
"""

from __future__ import annotations

__all__ = [
    "BeliefPlanError",
    "InvalidBelief",
    "InvalidProblem",
    "InvalidArgument",
    "UnknownDomain",
    "ParseError",
    "FusionError",
    "OutsidePlan",
    "OutputError",
]


class BeliefPlanError(Exception):
    """Root of every exception beliefplan raises on purpose."""


class InvalidBelief(BeliefPlanError, ValueError):
    """A belief was built from invalid numbers.

    Raised for probabilities that are negative or do not sum to one within the
    stated tolerance, covariances that are not symmetric positive definite,
    shapes that do not agree, and NaN or infinite entries.  The message names
    the offending value and what was expected.
    """


class InvalidProblem(BeliefPlanError, ValueError):
    """A problem, domain parameter or planner option is out of range."""


class InvalidArgument(InvalidProblem, TypeError):
    """A public function was given an argument of the wrong kind.

    A domain name where a problem is expected (``evaluate("tiger", plan)``),
    arguments swapped (``evaluate(plan, problem)``), a seed that is not one.
    The message names the function, the argument and what was expected.  It
    is an :class:`InvalidProblem` (so ``except InvalidProblem`` keeps catching
    misuse) and a ``TypeError``, as Python's own wrong-type errors are.
    """


class UnknownDomain(BeliefPlanError, KeyError):
    """``make`` was asked for a domain name that is not registered.

    The message lists the registered names.
    """

    def __str__(self) -> str:  # KeyError would repr() the message
        return str(self.args[0]) if self.args else ""


class ParseError(BeliefPlanError, ValueError):
    """A file (Cassandra ``.pomdp``, scenario TOML, ...) is malformed.

    Attributes
    ----------
    line : int or None
        One-based line number of the offending text, when known.
    path : str or None
        The file being read, when known.
    """

    def __init__(self, message: str, *, line: int | None = None, path: str | None = None):
        where = ""
        if path is not None:
            where += f"{path}:"
        if line is not None:
            where += f"{line}:"
        super().__init__(f"{where} {message}" if where else message)
        self.line = line
        self.path = path


class FusionError(BeliefPlanError, ValueError):
    """Bayes fusion (eq. 1-2) left no probability mass.

    Raised when an observation is impossible under the prior, for example when
    the Mahalanobis gate of eq. 5 rejects every mixture component.
    """


class OutsidePlan(BeliefPlanError, RuntimeError):
    """A measurement falls in none of a plan's branches (or in more than one).

    Raised by the executor (:meth:`beliefplan.Plan.executor`) and by
    :func:`beliefplan.evaluate` when a problem's outcome is covered by no
    branch of the plan; the message names the measurement or outcome and
    lists the branches' conditions.
    """



class OutputError(BeliefPlanError, OSError):
    """An output file or folder cannot be written (an empty path, a missing or read-only folder).

    The message names the path the user gave (never a temporary file) and the
    reason; :mod:`beliefplan.files` raises it before any work where it can.
    """

    def __init__(self, message: str):
        super().__init__(message)

    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""
