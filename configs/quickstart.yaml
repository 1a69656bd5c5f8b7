# Quickstart: the Vantage method on Lift with BC (cpu preset), sized for a 2-core laptop without a GPU
# (`make demo`; its measured time and numbers are in BENCHMARKS.md). π0 is shipped: training a π0 that
# succeeds at the default view takes about an hour on one core, so the run starts from
# checkpoints/lift_bc_cpu_faces50 (checkpoints/README.md says how it was trained and how to retrain it).
name: quickstart
task: Lift
seed: 0                   # every fine-tune
image_size: 84            # the shipped π0's images: 84 px drawn with the faces50 profile
render_profile: faces50
demos:
  episodes: 30            # D0 and every Dθ: the first 30 scripted episodes of seed 0 (π0 saw the first 200)
  seed: 0
policy:
  family: bc
  preset: cpu
  checkpoint: checkpoints/lift_bc_cpu_faces50   # from the repository root, where `make demo` runs
# each fine-tune restarts from π0 on D0 ∪ Dθ with the preset's fine-tune settings
# (warm-up 100, cosine, 3 epochs ≈ 260 steps here)
finetune: {}
evaluation:
  # the BO objective: success over these 8 views (the default view and moderate ones around it;
  # grid:NxM would include Θ's edges: overhead and table-level views)
  views: "0,0;-60,0;60,0;-30,-20;30,-20;-30,20;30,20;0,40"
  rollouts: 2
  horizon: 130            # the task's is 200; this π0's successful rollouts end within 120 steps
  dynamic: true           # the final evaluation adds the six moving-camera paths
  seed: 0                 # the search's scenes
  final_seed: 1           # π0 and the pick re-evaluated on held-out scenes: the pick's search score is biased up
study:
  strategy: vantage
  n_init: 2               # initial views, then `rounds` rounds of `q` views chosen by q-UCB: 6 fine-tunes,
  rounds: 2               # two at a time on the two workers
  q: 2
execution:
  executor: local
  workers: 2
