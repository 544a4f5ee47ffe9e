# TS+LR, the classical anchor (MOABB's own TSLR pipeline, with a band-pass inside):
# 8-30 Hz band-pass at 250 Hz, OAS covariances, Riemannian tangent space,
# logistic regression. No training epochs, so no epoch budget.
name: TS+LR
paradigms:
  - LeftRightImagery
  - MotorImagery
citations:
  - https://doi.org/10.1016/j.neucom.2012.12.039
pipeline:
  - name: BandPassFilter
    from: skeegvid.preprocessing
    parameters:
      sfreq: 250.0
      l_freq: 8.0
      h_freq: 30.0
  - name: Covariances
    from: pyriemann.estimation
    parameters:
      estimator: oas
  - name: TangentSpace
    from: pyriemann.tangentspace
    parameters:
      metric: riemann
  - name: LogisticRegression
    from: sklearn.linear_model
    parameters:
      C: 1.0
      max_iter: 1000
