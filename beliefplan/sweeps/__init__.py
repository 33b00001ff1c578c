"""Plans for many situations, their patterns, and planning rules (the paper's future work).

``beliefplan.sweeps`` is not imported by ``import beliefplan``: it needs the
``sweep`` extra (``pip install -e '.[sweep]'``: dask[distributed], pyarrow,
scikit-learn), which the core never imports.
"""
