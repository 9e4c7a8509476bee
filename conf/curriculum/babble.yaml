# Only build the PPS graph (the paper's first stage).
stages:
  babble:
    type: babble
    params: {nodes: 3000, sigma_fraction: 0.1}
    paper: {nodes: 3000, chain_edges: 2999}
