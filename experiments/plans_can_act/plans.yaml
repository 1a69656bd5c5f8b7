# Collection plans at equal demonstrations on PickPlaceCan with ACT, over three seeds: the three plans that led on
# Lift (the uniform camera per demonstration, stair order, vantage_cover at K = 4) against VR-4, each one
# fine-tune of the shipped Can ACT π0 (400 demonstrations at the default view, 7.7% over Θ) on D0 ∪ 200 added
# demonstrations, with the Can table's fine-tune (1 epoch of D0 ∪ Dθ); held-out scenes of their own per view and
# rollout. experiments/plans_can_act/README.md.
name: plans_can_act
task: PickPlaceCan
seed: 0
seeds: [0, 1, 2]          # every column once per training and strategy seed, paired on the same scenes
reference: vr4
image_size: 84
render_profile: faces50
demos:
  episodes: 400
  seed: 0
  per_view: 50            # each plan view's first 50 demonstrations: 4 × 50 = 200 new ones
policy:
  family: act
  preset: cpu
  checkpoint: checkpoints/can400_act_cpu_16epochs
finetune: {epochs: 1}
evaluation:
  views: "-90,-30;-45,-30;0,-30;45,-30;90,-30;-90,-15;-30,-15;0,-15;30,-15;90,-15;-90,0;-45,0;0,0;45,0;90,0;-90,15;-45,15;0,15;45,15;90,15;-90,30;-45,30;0,30;45,30;90,30;0,-45"
  rollouts: 4             # the cover search's objective (seed 0 scenes)
  envs: 8
  final_rollouts: 4       # over Θ: 26 views × 4 on held-out scenes
  final_default_rollouts: 50
  final_seed: 1
  dynamic: true
  seed: 0
study:
  seed: 0
  n_init: 4               # vantage_cover: 4 + 1 round of 4 single-view fine-tunes, then the set's
  rounds: 1
  q: 4
  set_size: 4
  optimizer:
    candidates: [[-77.14, -30], [-51.43, -30], [-25.71, -30], [0, -30], [25.71, -30], [51.43, -30], [77.14, -30], [-77.14, 0], [-51.43, 0], [-25.71, 0], [0, 0], [25.71, 0], [51.43, 0], [77.14, 0], [-77.14, 30], [-51.43, 30], [-25.71, 30], [0, 30], [25.71, 30], [51.43, 30], [77.14, 30]]
compare:
  - {name: vr4, strategy: vr, vr_views: 4}
  - {name: cover4, strategy: vantage_cover, set_size: 4}
camera_plans:
  - {name: uniform_200x1, cameras: uniform, demos: 200}
  - {name: stair_50x4, cameras: stair, demos: 50, views_per_demo: 4}
execution:
  executor: local
  workers: 1
