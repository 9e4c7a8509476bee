# ppsframework: what to run.  Groups: body/, perception/, scene/, curriculum/, experiment/.
defaults:
  - schema
  - body: baxter
  - perception: color
  - scene: three_blocks
  - curriculum: default
  - experiment: null  # an override file of conf/experiment/ (experiment=measured, ...)
  - _self_

seed: 0

hydra:
  run:
    dir: runs/${now:%Y-%m-%d_%H-%M-%S}
  sweep:  # pps-run -m seed=0,1,2 ...: one run directory per seed (then pps-seeds on them)
    dir: runs/sweep_${now:%Y-%m-%d_%H-%M-%S}
    subdir: ${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [parallel.workers]  # it does not change a run's records
