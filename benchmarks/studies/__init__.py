"""The studies that choose and check the estimators' parameters.

* ``python -m benchmarks.studies.defaults``: the defaults on every task they
  are meant for, against zero velocity and a ridge AR;
* ``python -m benchmarks.studies.defaults_validation``: parameter sets scored
  on held-out blocks of the training part, where a default is chosen;
* ``python -m benchmarks.studies.recipe_validation``: the ``skgru
  reproduce`` recipe on the validation tail it was chosen on;
* ``python -m benchmarks.studies.cmu``: the CMU motion-prediction benchmark,
  by the field's protocol;
* ``python -m benchmarks.studies.cmu_validation``: parameter sets
  cross-validated over the CMU benchmark's training takes;
* ``python -m benchmarks.studies.sampling_validation``: samples at
  ``noise_scale=1`` from networks trained without a block of the MIT walk's
  training part, seeded from it.

See ``benchmarks/README.md``.
"""
