"""How large a ``.pomdp`` file may be: the limits the reader checks before it allocates.

The reader holds a file's transitions and observations sparse -- one CSR
matrix per action for ``T[a, s, s']`` and ``O[a, s', o]``, built from the
entries directly -- and its rewards as the entries themselves, so what a file
costs is mostly its *non-zeros*: :data:`MAX_NONZEROS` bounds the numbers the
``T:`` and ``O:`` entries make, counted as each entry is read (a wildcard
entry counts every cell it covers), and a file that asks for more fails at
that entry.  What does not depend on the non-zeros follows from the three
counts of the preamble: the reader's per-row bookkeeping, the costs, the
planner's one-step matrix and the beliefs of a horizon-2 plan
(:func:`memory_needed`).  The reader checks each count as soon as it is
declared, and that memory as soon as the counts known so far (an undeclared
one taken as 1) make it too large: such a file fails at its ``states:``,
``actions:`` or ``observations:`` line, before a name or an array is built.
The file itself is read only up to :data:`MAX_FILE_BYTES`, and numbers beyond
:data:`MAX_ABS_VALUE` are refused at their token.

The numbers were measured on a 2-core, 24 GiB machine (see "Limits" in
``docs/pomdp-files.md``).

>>> memory_needed(2, 3, 2)  # Tiger: 2 states, 3 actions, 2 observations
1984
>>> memory_needed(200_000, 16, 256) > MAX_MEMORY
True
"""

from __future__ import annotations

from beliefplan.pomdp.storage import dense_search

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_STATES",
    "MAX_ACTIONS",
    "MAX_OBSERVATIONS",
    "MAX_COUNTS",
    "MAX_MEMORY",
    "MAX_NONZEROS",
    "MAX_ABS_VALUE",
    "memory_needed",
    "format_bytes",
]

#: The largest file read, in bytes (its tokens cost about 60 bytes each to hold).
MAX_FILE_BYTES = 16 * 2**20

#: The most states a file may declare (the memory limit binds first with many actions or observations).
MAX_STATES = 1_000_000

#: The most actions a file may declare (the memory limit binds first: about 6,600 with 1 state).
MAX_ACTIONS = 10_000

#: The most observations a file may declare: a plan of horizon 2 has up to
#: ``1 + Z + Z^2`` nodes, each with its belief.
MAX_OBSERVATIONS = 256

#: The limits above by section name.
MAX_COUNTS = {"states": MAX_STATES, "actions": MAX_ACTIONS, "observations": MAX_OBSERVATIONS}

#: The most memory, in bytes, that :func:`memory_needed` may estimate for a file.
MAX_MEMORY = 2**30

#: The most numbers the ``T:`` entries, and the ``O:`` entries, may make, each (a cell
#: that a later entry overrides still counts while it is held).
MAX_NONZEROS = 2**23

#: The largest magnitude of a number in a file: sums over the longest plan
#: (10,000 steps) and the squares the simulator forms stay finite.
MAX_ABS_VALUE = 1e100


def memory_needed(n_states: int, n_actions: int, n_observations: int) -> int:
    """Bytes that reading and planning a file of this shape hold at once, whatever its non-zeros.

    With ``S`` states, ``A`` actions and ``Z`` observations, 8 bytes for each
    of ``S (A (8 + 3 Z) + Z^2)`` numbers: per action and state the reader's
    row bookkeeping of ``T`` and ``O`` (2), the costs (1), the planner's
    one-step matrix (``1 + Z``), a node's predicted joint (``Z``), the
    informed bounds' backups (4) and ``Z`` children of a horizon-2 plan's root,
    and ``Z^2`` leaves.  Where the planner works on dense arrays
    (:func:`beliefplan.pomdp.storage.dense_search`), add its products
    ``T O`` twice (``A S^2 Z`` each) and the dense backups of its bounds
    (``3 A^2 S Z``).  (Whether it does depends on the non-zeros too; the estimate
    counts the dense path wherever it could be taken.)

    Parameters
    ----------
    n_states, n_actions, n_observations : int
        ``S``, ``A``, ``Z`` (at least 1 each).

    Returns
    -------
    int
    """
    S, A, Z = n_states, n_actions, n_observations
    need = 8 * S * (A * (8 + 3 * Z) + Z * Z)
    if dense_search(A, S, Z):  # the dense path may be taken: its memory counts
        need += 8 * A * S * Z * (2 * S + 3 * A)
    return need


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
