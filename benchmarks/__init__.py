"""Benchmarks of beliefplan: ``python -m benchmarks --suite quick|full`` (see :mod:`benchmarks.runner`)."""
