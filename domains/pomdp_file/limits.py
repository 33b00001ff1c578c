"""How large a ``.pomdp`` file may be: the limits the reader checks before it allocates.

The reader holds a file's transitions and observations sparse -- one CSR
matrix per action for ``T[a, s, s']`` and ``O[a, s', o]``, built from the
entries directly -- and its rewards as the entries themselves, so what a file
costs is what its shape needs (:func:`memory_needed`: the reader's per-row
bookkeeping, the costs, the planner's one-step matrix and the beliefs of a
horizon-2 plan) plus what its *non-zeros* need (:data:`BYTES_PER_NONZERO`
each).  The non-zeros that the ``T:`` and ``O:`` entries make are counted as
each entry is read (a wildcard entry counts every cell it covers) against
:func:`nonzero_budget`, what :data:`MAX_MEMORY` leaves after the shape, and
a file that asks for more fails at that entry.  The reader checks each count as soon as it is
declared, and that memory as soon as the counts known so far (an undeclared
one taken as 1) make it too large: such a file fails at its ``states:``,
``actions:`` or ``observations:`` line, before a name or an array is built.
The file itself is read only up to :data:`MAX_FILE_BYTES`, and numbers beyond
:data:`MAX_ABS_VALUE` are refused at their token.

The numbers were measured on a 2-core, 24 GiB machine (see "Limits" in
``docs/pomdp-files.md``).

>>> memory_needed(2, 3, 2)  # Tiger: 2 states, 3 actions, 2 observations
2192
>>> memory_needed(200_000, 16, 256) > MAX_MEMORY
True
"""

from __future__ import annotations

from beliefplan.pomdp import dense_search

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_STATES",
    "MAX_ACTIONS",
    "MAX_OBSERVATIONS",
    "MAX_COUNTS",
    "MAX_MEMORY",
    "MAX_NONZEROS",
    "BYTES_PER_NONZERO",
    "MAX_ABS_VALUE",
    "MAX_BOUND_WORK",
    "memory_needed",
    "nonzero_budget",
    "format_bytes",
]

#: The largest file read, in bytes (its tokens cost about 60 bytes each to hold).
MAX_FILE_BYTES = 16 * 2**20

#: The most states a file may declare (the memory limit binds first with many actions or observations).
MAX_STATES = 1_000_000

#: The most actions a file may declare.
MAX_ACTIONS = 10_000

#: The most observations a file may declare: a plan of horizon 2 has up to
#: ``1 + Z + Z^2`` nodes, each with its belief.
MAX_OBSERVATIONS = 256

#: The limits above by section name.
MAX_COUNTS = {"states": MAX_STATES, "actions": MAX_ACTIONS, "observations": MAX_OBSERVATIONS}

#: The most memory, in bytes, that :func:`memory_needed` may estimate for a file.
MAX_MEMORY = 2**30

#: The most numbers the ``T:`` and ``O:`` entries may make together (a cell that a later
#: entry overrides still counts while it is held); fewer where the shape leaves less room
#: (:func:`nonzero_budget`).
MAX_NONZEROS = 6_000_000

#: What one non-zero of ``T`` or ``O`` costs while a file is read and planned, in bytes: the
#: reader's entries and their resolution into rows (about 150), the CSR matrices (12).
BYTES_PER_NONZERO = 170

#: The most multiply-adds ``A^2 S Z`` that one step of the planner's informed bounds may take
#: (the fast informed bound backs up one vector per action through every action and
#: observation: about 10 s a step at this size on this machine).
MAX_BOUND_WORK = 10**9

#: The largest magnitude of a number in a file: sums over the longest plan
#: (10,000 steps) and the squares the simulator forms stay finite.
MAX_ABS_VALUE = 1e100


def memory_needed(n_states: int, n_actions: int, n_observations: int) -> int:
    """Bytes that reading and planning a file of this shape hold at once, besides its non-zeros.

    With ``S`` states, ``A`` actions and ``Z`` observations, 8 bytes for each
    of ``S (A (10 + 7 Z) + Z^2 + 10)`` numbers: per action and state the
    reader's row bookkeeping, the costs, the planner's one-step matrix
    (``1 + Z``), the bounds' backups, and a node's predicted joint with its
    posteriors and their memo keys (``5 Z``); ``Z^2`` leaves of a horizon-2
    plan; the state's name and the start.  And ``A^2 Z``: a node's
    branch-and-bound bounds every action's outcomes against every lower
    vector (one per action).  Where the planner may work on
    dense arrays (:func:`beliefplan.pomdp.storage.dense_search`: their size
    allows it; whether it does depends on the non-zeros too), add its products
    ``T O`` twice (``2 A S^2 Z``) and the dense bounds' candidates and backups
    (``A S (S + Z + 2)``).  The non-zeros cost :data:`BYTES_PER_NONZERO` each
    on top (:func:`nonzero_budget`).  The constants were fitted to the peak
    resident memory of files at the corners of the limits (docs/pomdp-files.md).

    Parameters
    ----------
    n_states, n_actions, n_observations : int
        ``S``, ``A``, ``Z`` (at least 1 each).

    Returns
    -------
    int
        ``8 S (A (10 + 7 Z) + Z^2 + 10) + 8 A^2 Z``, plus ``8 A S (2 S Z + S + Z + 2)``
        where the dense path may be taken.
    """
    S, A, Z = n_states, n_actions, n_observations
    need = 8 * S * (A * (10 + 7 * Z) + Z * Z + 10) + 8 * A * A * Z
    if dense_search(A, S, Z):
        need += 8 * A * S * (2 * S * Z + S + Z + 2)
    return need


def nonzero_budget(n_states: int, n_actions: int, n_observations: int) -> int:
    """How many non-zeros of ``T`` and ``O`` together a file of this shape may make.

    What :data:`MAX_MEMORY` leaves after :func:`memory_needed`, at
    :data:`BYTES_PER_NONZERO` each, and at most :data:`MAX_NONZEROS`.

    >>> nonzero_budget(2, 3, 2) == MAX_NONZEROS
    True
    """
    room = MAX_MEMORY - memory_needed(n_states, n_actions, n_observations)
    return int(max(0, min(MAX_NONZEROS, room // BYTES_PER_NONZERO)))


def format_bytes(n: float) -> str:
    """``n`` bytes in the largest binary unit that keeps it at least 1 (``'1.5 GiB'``).

    Three significant digits, trailing zeros dropped:

    >>> format_bytes(2**30), format_bytes(1.006 * 2**30), format_bytes(1536 * 2**20), format_bytes(10)
    ('1 GiB', '1.01 GiB', '1.5 GiB', '10 bytes')
    """
    for unit, size in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if n >= size:
            x = n / size
            digits = 0 if x >= 100 else 1 if x >= 10 else 2
            text = f"{x:.{digits}f}"
            return (text.rstrip("0").rstrip(".") if "." in text else text) + f" {unit}"
    return f"{int(n)} bytes"
