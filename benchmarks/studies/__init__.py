"""The studies that choose and check the estimators' parameters.

* ``python -m benchmarks.studies.defaults``: the defaults on every task they
  are meant for, against zero velocity and a ridge AR;
* ``python -m benchmarks.studies.defaults_validation``: parameter sets scored
  on held-out blocks of the training part, where a default is chosen;
* ``python -m benchmarks.studies.recipe_validation``: the ``skgru
  reproduce`` recipe on the validation tail it was chosen on;
* ``python -m benchmarks.studies.cmu``: the CMU motion-prediction benchmark,
  by the field's protocol.

See ``benchmarks/README.md``.
"""
