# Quickstart: the whole Vantage pipeline on Lift with BC (cpu preset), a small budget and a reduced
# view set, sized for a 2-core laptop without a GPU (`make demo`; measured time in BENCHMARKS.md).
name: quickstart
task: Lift
seed: 0                   # π0 training and every fine-tune
image_size: 84
demos:
  episodes: 30            # scripted expert episodes (the successful ones are kept)
  seed: 0
policy:
  family: bc
  preset: cpu
# each fine-tune restarts from π0 on D0 ∪ Dθ with the preset's fine-tune settings (3 epochs ≈ 270 steps here)
finetune: {}
evaluation:
  # the BO objective: success over these 8 views (the default view and moderate ones around it;
  # grid:NxM would include Θ's edges: overhead and table-level views)
  views: "0,0;-60,0;60,0;-30,-20;30,-20;-30,20;30,20;0,40"
  rollouts: 2
  dynamic: true           # the final evaluation adds the six moving-camera paths
  seed: 0
study:
  strategy: vantage
  n_init: 3               # initial views, then `rounds` rounds of `q` views chosen by q-UCB
  rounds: 1
  q: 3
execution:
  executor: local
  workers: 2
