"""skgru's benchmarks, in two parts (not part of the installed package).

* :mod:`benchmarks.speed`: how fast skgru trains and generates next to a
  hand-written torch loop and skorch (``python -m benchmarks.speed.run``).
  It uses skorch, which skgru does not depend on at run time
  (``pip install skgru[benchmark]``).
* :mod:`benchmarks.studies`: the studies that choose and check the
  estimators' parameters: the defaults on every task they are meant for
  (``python -m benchmarks.studies.defaults``), defaults chosen on held-out
  blocks of the training part (``benchmarks.studies.defaults_validation``),
  the ``skgru reproduce`` recipe on its validation tail
  (``benchmarks.studies.recipe_validation``) and the CMU motion-prediction
  benchmark (``benchmarks.studies.cmu``).

Both write into ``benchmarks/results/`` by default (``--out DIR`` elsewhere).
"""
