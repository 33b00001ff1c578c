"""Plans for many situations, their patterns, and planning rules (the paper's future work).

``beliefplan.sweeps`` is not imported by ``import beliefplan``: it needs the
``sweep`` extra (``pip install -e '.[sweep]'``: dask[distributed], pyarrow,
scikit-learn), which the core never imports, and imports those packages only
when a sweep runs or a store is read (``from beliefplan.sweeps import sweep`` is
cheap).
"""

from .run import SweepResult, sweep

__all__ = ["SweepResult", "sweep"]
