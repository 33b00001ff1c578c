"""Studies of the decomposed planner (docs/decomposition.md)."""
