# ppsframework: what to run.  Groups: body/, perception/, scene/, curriculum/, experiment/.
defaults:
  - schema
  - body: baxter
  - perception: color
  - scene: three_blocks
  - curriculum: default
  - experiment: null  # an override file of conf/experiment/ (experiment=practice, ...)
  - _self_

seed: 0

# The seed's placement streams, which a stage's `placements` names: a stream is the placements
# drawn from (seed, its number), so a name with a number of its own is a new stream of fresh
# placements, none among another stream's.  train and test are the paper's 40 and 40; eval is
# further unseen placements (never learned from); practice… are fresh placements the agent may
# learn on after training (the default's rounds of practice; objects…, experiment=objects').
placements: {train: 1001, test: 1002, eval: 1003, practice: 1004, practice2: 1005, practice3: 1006,
             practice4: 1007, practice5: 1008, practice6: 1009, practice7: 1010,
             objects: 1011, objects2: 1012, objects3: 1013, objects4: 1014, practice8: 1015}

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
