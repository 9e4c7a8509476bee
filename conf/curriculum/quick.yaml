# The same stages, small enough for tests and smoke runs.
stages:
  - name: babble
    type: babble
    params:
      nodes: 300
      sigma_fraction: 0.1
