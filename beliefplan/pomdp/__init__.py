"""Finite POMDPs: the model, its vectorized search and its bounds.

* :mod:`.model` -- :class:`DiscretePOMDP`, the arrays of a finite POMDP as a
  :class:`~beliefplan.Problem`;
* :mod:`.search` -- the planner's recurrence vectorized per node for it;
* :mod:`.bounds` -- the informed bounds that guide that search;
* :mod:`.arrays` -- :class:`SparseArrays`, the model's arrays with transitions and
  observations held sparse, which the solvers read;
* :mod:`.storage` -- how the model holds each table, dense or as CSR matrices
  (whichever is smaller), and when the search uses dense products;
  :func:`~.storage.dense_search` and :func:`~.storage.row_products`, which a file reader
  also uses, are exported here for it.
"""

from .arrays import SparseArrays
from .model import DiscretePOMDP
from .storage import dense_search, row_products

__all__ = ["DiscretePOMDP", "SparseArrays", "dense_search", "row_products"]
