# The paper's protocol, in order.  Each stage: a unique name, a registered type, its params.
stages:
  - name: babble
    type: babble
    params:
      nodes: 3000
      sigma_fraction: 0.1
