"""Speed and memory benchmarks of skgru; run them with ``python -m benchmarks.run``.

Not part of the installed package: this folder uses skorch, which skgru does
not depend on at run time (``pip install skgru[benchmark]``).
"""
