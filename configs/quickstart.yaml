# Quickstart (`make demo`, about 10 minutes on a 2-core laptop without a GPU): on Lift with BC, does
# spreading new demonstrations over a few camera views beat π0, and beat searching for one best view?
# Three columns, evaluated on the same held-out scenes (a scene of its own per view and rollout):
#   base    π0, trained on 200 demonstrations from the default view (shipped: checkpoints/lift_bc_cpu_faces50,
#           checked by digest; checkpoints/README.md says how it was trained and how to retrain it)
#   vantage the paper's single-view search: 2 initial views + 1 round of 2 by GP + q-UCB, each a fine-tune
#           of π0 on D0 ∪ Dθ (50 demonstrations from view θ); the best one is the column
#   vr4     one fine-tune on D0 ∪ 4 random views × 50 demonstrations (viewpoint randomization, VR-4)
# The report's first line says which won over Θ, by how much, and whether the run establishes it.
name: quickstart
task: Lift
seed: 0                   # every fine-tune
image_size: 84            # the shipped π0's images: 84 px drawn with the faces50 profile
render_profile: faces50
demos:
  episodes: 50            # D0 and every Dθ: the first 50 scripted episodes of seed 0 (π0 saw the first 200)
  seed: 0
policy:
  family: bc
  preset: cpu
  checkpoint: checkpoints/lift_bc_cpu_faces50   # from the repository root, where `make demo` runs
# each fine-tune restarts from π0 on D0 ∪ Dθ with the preset's fine-tune settings (warm-up 100, cosine, 3 epochs)
finetune: {}
evaluation:
  # the search's objective: success over 8 views around the default one, 2 rollouts each (seed 0)
  views: "0,0;-60,0;60,0;-30,-20;30,-20;-30,20;30,20;0,40"
  rollouts: 2
  # over Θ: the documented 26-view subset of grid67 (h ∈ {±90, ±45, 0} on the v = -30, 0, 15, 30 rows,
  # h ∈ {±90, ±30, 0} on the v = -15 row, and the overhead view), 4 rollouts each on held-out scenes (seed 1)
  final_views: "-90,-30;-45,-30;0,-30;45,-30;90,-30;-90,-15;-30,-15;0,-15;30,-15;90,-15;-90,0;-45,0;0,0;45,0;90,0;-90,15;-45,15;0,15;45,15;90,15;-90,30;-45,30;0,30;45,30;90,30;0,-45"
  final_rollouts: 4
  final_seed: 1
  horizon: 130            # the task's is 200; this π0's successful rollouts end within 120 steps
  envs: 8                 # environments stepped in lockstep per evaluation job (one batched policy call)
  dynamic: true           # the final evaluation adds the six moving-camera paths
  seed: 0
study:
  n_init: 2
  rounds: 1
  q: 2
compare:
  - {name: vantage, strategy: vantage}
  - {name: vr4, strategy: vr, vr_views: 4}
execution:
  executor: local
  workers: 2
