# K views for one fine-tune on Lift at CPU scale (docs/benchmarks/tasks.md, "K views for one fine-tune"): the same π0,
# demonstrations, candidate mounts, objective and seeds as configs/lift_cpu_table1.yaml, and the same
# run folder (--out runs/lift_cpu_table1), so every single-view fine-tune the table run made is found
# by key, and those the recorded landscape holds are read from it (study.recorded). Compared at equal
# views (K) and equal demonstrations per view (200): K random mounts in one fine-tune (VR-K), K space-filling mounts (grid-K), and
# vantage_cover (one search of 12 single-view fine-tunes, then the K that cover the objective's views
# best together, and their fine-tune). vantage_set (a search per view of the set, 12 fine-tunes each)
# is the expensive arm: about 12 more fine-tunes for K = 2 (each ~20 CPU-minutes here); with K = 1 it
# is that same seeded search's best single view (vset1: one view × 200, no fine-tune of its own).
# At equal total demonstrations (the *_100 and *_50 columns): K views × 200/K demos each, against vset1.
name: lift_cpu_sets
task: Lift
seed: 0
image_size: 84
render_profile: faces50  # the fast profile: D0, every Dθ and every evaluation frame are drawn with it
demos:
  episodes: 200
  seed: 0
policy:
  family: bc
  preset: cpu
  # π0 as this config's own train step makes it (checkpoints/README.md: how, and the numbers it scores);
  # delete the line to train it again here (about an hour on one core)
  checkpoint: checkpoints/lift_bc_cpu_faces50
# every fine-tune: the BC cpu preset's fine-tune settings (warm-up + cosine, 3 epochs ≈ 1770 steps here)
finetune: {}
evaluation:
  # a documented 26-view subset of grid67: h ∈ {±90, ±45, 0} on the v = -30, 0, 15, 30 rows,
  # h ∈ {±90, ±30, 0} on the v = -15 row, and the overhead view (0, -45); 4 rollouts each, kept per view
  # (what the composite model learns from)
  views: "-90,-30;-45,-30;0,-30;45,-30;90,-30;-90,-15;-30,-15;0,-15;30,-15;90,-15;-90,0;-45,0;0,0;45,0;90,0;-90,15;-45,15;0,15;45,15;90,15;-90,30;-45,30;0,30;45,30;90,30;0,-45"
  rollouts: 4
  envs: 8   # environments stepped in lockstep per evaluation job (benchmarks/engine.py)
  # the tables: π0 and every selection re-evaluated on held-out scenes (seed 1), 4 rollouts per view,
  # at the default view and under the six moving-camera paths
  final_rollouts: 4
  final_seed: 1
  dynamic: true
  seed: 0
  # this table and its recorded landscape were measured with rollout i starting from the same scene
  # at every view (the protocol before per-view scenes); the default, per_view, re-measures them
  scenes: shared
study:
  # the 21 mounts' single-view fine-tunes, recorded with configs/lift_cpu_table1.yaml (the same settings,
  # so the same fingerprint): the searches read their counts instead of fine-tuning again (README)
  recorded: landscapes/lift_bc_cpu_v2.json
  n_init: 4
  rounds: 2
  q: 4
  set_size: 2
  optimizer:
    candidates: [[-77.14, -30], [-51.43, -30], [-25.71, -30], [0, -30], [25.71, -30], [51.43, -30], [77.14, -30], [-77.14, 0], [-51.43, 0], [-25.71, 0], [0, 0], [25.71, 0], [51.43, 0], [77.14, 0], [-77.14, 30], [-51.43, 30], [-25.71, 30], [0, 30], [25.71, 30], [51.43, 30], [77.14, 30]]
compare:
  - {name: vr2, strategy: vr, vr_views: 2}
  - {name: grid2, strategy: grid_set, vr_views: 2}
  - {name: cover2, strategy: vantage_cover, set_size: 2}
  - {name: vset2, strategy: vantage_set, set_size: 2}
  - {name: vr4, strategy: vr, vr_views: 4}
  - {name: grid4, strategy: grid_set, vr_views: 4}
  - {name: cover4, strategy: vantage_cover, set_size: 4}
  - {name: vset1, strategy: vantage_set, set_size: 1}
  - {name: vr2_100, strategy: vr, vr_views: 2, demos_per_view: 100}
  - {name: grid2_100, strategy: grid_set, vr_views: 2, demos_per_view: 100}
  - {name: vr4_50, strategy: vr, vr_views: 4, demos_per_view: 50}
  - {name: grid4_50, strategy: grid_set, vr_views: 4, demos_per_view: 50}
execution:
  executor: local
  workers: 2
