# The paper's Table 1 (base, grid, standard, vantage) and Table 2 (VR with 1 and 8 views) for NutAssemblySquare
# at CPU scale, 200 scripted demos, with the same budget and protocol as configs/lift_cpu_table1.yaml
# (4 initial views + 2 rounds of 4 over the same 21 camera mounts, the same 26 objective views).
# The paper uses BC-Transformer here; on this machine ACT is the family that learnt Lift best (docs/benchmarks/policies.md,
# "Policies: every family on Lift"), and experiments/task_pi0/task_pi0.py measures whether its π0 meets this
# task's gate before this run is worth its cost.
name: square_cpu_table1
task: NutAssemblySquare
seed: 0
image_size: 84
render_profile: faces50  # the fast profile: D0, every Dθ and every evaluation frame are drawn with it
demos:
  episodes: 200
  seed: 0
  # recorded with DART noise on the expert's translation (192 of 200 kept): the data π0 was trained on,
  # whose recoveries lifted it from 1/50 to 5/50 at 15 epochs (docs/benchmarks/policies.md)
  action_noise: 0.2
policy:
  family: act
  preset: cpu
  # π0 as experiments/task_pi0/task_pi0.py trained it on these demos, 25 epochs (checkpoints/README.md: how, and
  # what it scores: 11/50 at the default view, below this task's 50% gate); delete the line to train
  # it again here with the preset's 15 epochs
  checkpoint: checkpoints/square200_dart0.2_act_cpu_25epochs
# every fine-tune: the ACT cpu preset's fine-tune settings with 1 epoch of D0 ∪ Dθ, as PickPlaceCan's
# config (there 1, 2 and 3 epochs measured alike at a far mount; docs/benchmarks/fine-tuning.md), at a third of the cost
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
  recorded: landscapes/square_act_cpu.json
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
