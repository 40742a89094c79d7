"""Speed and memory comparisons: skgru against a hand-written torch loop and skorch.

Run them with ``python -m benchmarks.speed.run`` (``--quick`` for a smoke
run); see ``benchmarks/README.md``. skorch is needed here only, never by
skgru itself (``pip install skgru[benchmark]``).
"""
