# The paper's Table 1 (base, grid, standard, vantage) and Table 2 (VR with 1 and 8 views) for Lift with
# BC at CPU scale (docs/benchmarks/tasks.md, "Lift at CPU scale"), 200 scripted demos. Every strategy gets the same budget (4 initial
# views + 2 rounds of 4), the same π0, demonstrations and evaluation seeds. To keep the cost within a
# few CPU hours, the search runs over a finite set of 21 camera mounts (a cell-centred 7 × 3 grid of Θ);
# `vantage landscape record` records all 21 in the same run folder, reusing what this run did.
name: lift_cpu_table1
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
  n_init: 4
  rounds: 2
  q: 4
  optimizer:
    candidates: [[-77.14, -30], [-51.43, -30], [-25.71, -30], [0, -30], [25.71, -30], [51.43, -30], [77.14, -30], [-77.14, 0], [-51.43, 0], [-25.71, 0], [0, 0], [25.71, 0], [51.43, 0], [77.14, 0], [-77.14, 30], [-51.43, 30], [-25.71, 30], [0, 30], [25.71, 30], [51.43, 30], [77.14, 30]]
compare:
  - {name: grid, strategy: grid}
  - {name: standard, strategy: random}
  - {name: vantage, strategy: vantage}
  - {name: vantage_composite, strategy: vantage, optimizer: {model: composite}}
  - {name: vr1, strategy: vr, vr_views: 1}
  - {name: vr8, strategy: vr, vr_views: 8}
execution:
  executor: local
  workers: 2
