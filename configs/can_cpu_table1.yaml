# The paper's Table 1 (base, grid, standard, vantage) and Table 2 (VR with 1 and 8 views) for PickPlaceCan
# at CPU scale, 400 scripted demos, with the same budget and protocol as configs/lift_cpu_table1.yaml
# (4 initial views + 2 rounds of 4 over the same 21 camera mounts, the same 26 objective views).
# The paper uses Diffusion Policy here; on this machine ACT is the family that learnt Lift best (docs/benchmarks/policies.md,
# "Policies: every family on Lift"), and experiments/task_pi0/task_pi0.py measures whether its π0 meets this
# task's gate before this run is worth its cost.
name: can_cpu_table1
task: PickPlaceCan
seed: 0
image_size: 84
render_profile: faces50  # the fast profile: D0, every Dθ and every evaluation frame are drawn with it
demos:
  episodes: 400
  seed: 0
  per_view: 200   # each fine-tune view's Dθ: the first 200 demos re-rendered there (VR-8: 8 × 200)
policy:
  family: act
  preset: cpu
  # π0 as experiments/task_pi0/task_pi0.py trained it on these 400 demos (checkpoints/README.md: how, and what it
  # scores); delete the line to train it again here (about 4.5 hours on one core)
  checkpoint: checkpoints/can400_act_cpu_16epochs
# every fine-tune: the ACT cpu preset's fine-tune settings with 1 epoch of D0 ∪ Dθ (3,461 steps): on this
# π0, experiments/task_finetune/task_finetune.py measured 1, 2 and 3 epochs alike at a far mount (docs/benchmarks/fine-tuning.md)
finetune: {epochs: 1}
evaluation:
  # a documented 26-view subset of grid67: h ∈ {±90, ±45, 0} on the v = -30, 0, 15, 30 rows,
  # h ∈ {±90, ±30, 0} on the v = -15 row, and the overhead view (0, -45); 4 rollouts each, kept per view
  # (what the composite model learns from)
  views: "-90,-30;-45,-30;0,-30;45,-30;90,-30;-90,-15;-30,-15;0,-15;30,-15;90,-15;-90,0;-45,0;0,0;45,0;90,0;-90,15;-45,15;0,15;45,15;90,15;-90,30;-45,30;0,30;45,30;90,30;0,-45"
  rollouts: 4
  envs: 8   # environments stepped in lockstep per evaluation job (benchmarks/engine.py)
  # the tables: π0 and every selection re-evaluated on held-out scenes (seed 1), 4 rollouts per view
  # and under the six moving-camera paths, 20 at the default view (its own row of the tables)
  final_rollouts: 4
  final_default_rollouts: 20
  final_seed: 1
  dynamic: true
  seed: 0
  # this table and its recorded landscape were measured with rollout i starting from the same scene
  # at every view (the protocol before per-view scenes); the default, per_view, re-measures them
  scenes: shared
study:
  # the 21 mounts' single-view fine-tunes, recorded with this config by `vantage landscape record` (the
  # same settings, so the same fingerprint): the searches read their counts instead of fine-tuning again,
  # and only a strategy's final choice (and VR-8's fine-tune on eight views) is made before the held-out evaluation
  recorded: landscapes/can_act_cpu.json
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
  - {name: vantage_paper, strategy: vantage, preset: paper}
  - {name: vr1, strategy: vr, vr_views: 1}
  - {name: vr8, strategy: vr, vr_views: 8}
execution:
  executor: local
  workers: 2
