# ppsframework: what to run.  Groups: body/, perception/, scene/, curriculum/, experiment/.
defaults:
  - schema
  - body: baxter
  - perception: color
  - scene: three_blocks
  - curriculum: default
  - experiment: null  # an override file of conf/experiment/ (experiment=eval, ...)
  - _self_

seed: 0

hydra:
  run:
    dir: runs/${now:%Y-%m-%d_%H-%M-%S}
  sweep:  # pps-run -m seed=0,1,2 ...: one run directory per job, named by its overrides and the
    # same on every re-run, so re-running an interrupted sweep resumes each job where it stopped
    # (then pps-seeds runs/multirun)
    dir: runs/multirun
    subdir: ${hydra.job.override_dirname}
  job:
    chdir: false
    config:
      override_dirname:
        exclude_keys: [parallel.workers]  # it does not change a run's records
