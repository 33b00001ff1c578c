"""How large a ``.pomdp`` file may be: the limits the reader checks before it allocates.

The reader holds a file's arrays dense -- ``T[a, s, s']``, ``O[a, s', o]``
and ``R[a, s, s', o]`` -- and the planner derives more dense arrays from them
(the products ``T O`` per action, the backups of its bounds).  Their sizes
follow from the three counts of the preamble, so the reader checks each
count as soon as it is declared, and the memory the arrays will need as soon
as the counts known so far (an undeclared one taken as 1) make it too large:
a file that asks for too much fails at its ``states:``, ``actions:`` or
``observations:`` line, before a name or an array is built.  The file itself
is read only up to :data:`MAX_FILE_BYTES`, and numbers beyond
:data:`MAX_ABS_VALUE` are refused at their token.

The numbers were measured on a 2-core, 24 GiB machine (see "Limits" in
``docs/pomdp-files.md``): a file at any corner of the limits is read and
planned to horizon 2 in at most about 20 s and 1.03 GiB of resident memory.

>>> memory_needed(2, 3, 2)  # Tiger: 2 states, 3 actions, 2 observations
1824
>>> memory_needed(20_000, 3, 2) > MAX_MEMORY
True
"""

from __future__ import annotations

__all__ = [
    "MAX_FILE_BYTES",
    "MAX_STATES",
    "MAX_ACTIONS",
    "MAX_OBSERVATIONS",
    "MAX_COUNTS",
    "MAX_MEMORY",
    "MAX_ABS_VALUE",
    "memory_needed",
    "format_bytes",
]

#: The largest file read, in bytes (its tokens cost about 60 bytes each to hold).
MAX_FILE_BYTES = 16 * 2**20

#: The most states a file may declare (the memory limit binds first: about 5,000).
MAX_STATES = 10_000

#: The most actions a file may declare (the memory limit binds first: about 6,600).
MAX_ACTIONS = 10_000

#: The most observations a file may declare: a plan of horizon 2 has up to
#: ``1 + Z + Z^2`` nodes, each with its belief.
MAX_OBSERVATIONS = 256

#: The limits above by section name.
MAX_COUNTS = {"states": MAX_STATES, "actions": MAX_ACTIONS, "observations": MAX_OBSERVATIONS}

#: The most memory, in bytes, that :func:`memory_needed` may estimate for a file.
MAX_MEMORY = 2**30

#: The largest magnitude of a number in a file: sums over the longest plan
#: (10,000 steps) and the squares the simulator forms stay finite.
MAX_ABS_VALUE = 1e100


def memory_needed(n_states: int, n_actions: int, n_observations: int) -> int:
    """Bytes of the dense arrays that reading and planning a file of this shape hold at once.

    With ``S`` states, ``A`` actions and ``Z`` observations, 8 bytes for each
    entry of: ``T`` (``A S^2``) and ``O`` (``A S Z``) twice (the reader's and
    the problem's copies), ``R`` (``A S^2 Z``), the planner's products
    ``T O`` twice (``A S^2 Z`` each) and the backups of its bounds, three
    times ``A^2 S Z`` (:mod:`beliefplan.pomdp.bounds`).

    Parameters
    ----------
    n_states, n_actions, n_observations : int
        ``S``, ``A``, ``Z`` (at least 1 each).

    Returns
    -------
    int
        ``8 A S (2 S + 2 Z + 3 S Z + 3 A Z)``.
    """
    S, A, Z = n_states, n_actions, n_observations
    return 8 * A * S * (2 * S + 2 * Z + 3 * S * Z + 3 * A * Z)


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
