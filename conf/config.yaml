# ppsframework: what to run.  Groups: body/, perception/, scene/, curriculum/.
defaults:
  - schema
  - body: baxter
  - perception: color
  - scene: three_blocks
  - curriculum: paper
  - _self_

seed: 0

hydra:
  run:
    dir: runs/${now:%Y-%m-%d_%H-%M-%S}
  job:
    chdir: false
