"""Studies: scripts that measure a model choice and write the tables of the docs (not shipped)."""
