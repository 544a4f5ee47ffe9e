# A `contexts` file for moabb.benchmark(contexts=...): the shipped pipelines expect
# 250 Hz, so MOABB resamples every dataset to it. Not a pipeline (MOABB reads *.yml
# and *.py files as pipelines; this one ends in .yaml).
LeftRightImagery:
  resample: 250
MotorImagery:
  resample: 250
