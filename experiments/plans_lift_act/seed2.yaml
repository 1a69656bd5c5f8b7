# Collection plans at equal demonstrations on Lift with ACT (training and strategy seed 2 of 0, 1, 2): the BC
# plans experiment's columns, scenes and keys of everything but the policy (experiments/plans_lift_bc), with the
# shipped ACT π0, which already reaches 64% over Θ; each plan one fine-tune of it with the ACT cpu preset's
# fine-tune settings. experiments/plans_lift_act/README.md.
name: plans_lift_act_seed2
task: Lift
seed: 2                 # every fine-tune
image_size: 84
render_profile: faces50
demos:
  episodes: 200
  seed: 0
  per_view: 50            # each plan view's first 50 demonstrations: 4 × 50 = 200 new ones
policy:
  family: act
  preset: cpu
  checkpoint: checkpoints/lift_act_cpu_faces50   # 64% over Θ from the default view alone
finetune: {}
evaluation:
  views: "-90,-30;-45,-30;0,-30;45,-30;90,-30;-90,-15;-30,-15;0,-15;30,-15;90,-15;-90,0;-45,0;0,0;45,0;90,0;-90,15;-45,15;0,15;45,15;90,15;-90,30;-45,30;0,30;45,30;90,30;0,-45"
  rollouts: 4             # the cover search's objective (seed 0 scenes)
  envs: 8
  final_rollouts: 4       # over Θ: 26 views × 4 on held-out scenes
  final_default_rollouts: 50   # the default view kept? 50 rollouts resolve a 5-point loss better than 4
  final_seed: 1
  dynamic: true
  seed: 0
study:
  seed: 2               # VR's draw and the cover search's design
  n_init: 4               # vantage_cover: 4 + 1 round of 4 single-view fine-tunes, then the set's
  rounds: 1
  q: 4
  set_size: 4
  optimizer:
    candidates: [[-77.14, -30], [-51.43, -30], [-25.71, -30], [0, -30], [25.71, -30], [51.43, -30], [77.14, -30], [-77.14, 0], [-51.43, 0], [-25.71, 0], [0, 0], [25.71, 0], [51.43, 0], [77.14, 0], [-77.14, 30], [-51.43, 30], [-25.71, 30], [0, 30], [25.71, 30], [51.43, 30], [77.14, 30]]
compare:
  - {name: vr4, strategy: vr, vr_views: 4}
  - {name: grid4, strategy: grid_set, vr_views: 4, optimizer: {candidates: [[-77.14, -30], [-51.43, -30], [-25.71, -30], [0, -30], [25.71, -30], [51.43, -30], [77.14, -30], [-77.14, 0], [-51.43, 0], [-25.71, 0], [25.71, 0], [51.43, 0], [77.14, 0], [-77.14, 30], [-51.43, 30], [-25.71, 30], [0, 30], [25.71, 30], [51.43, 30], [77.14, 30]]}}
  - {name: cover4, strategy: vantage_cover, set_size: 4}
  - {name: plansearch4, strategy: plan_search, set_size: 4}   # 4 design plans + 1 round of 4, each a whole 4-view plan
camera_plans:             # a camera per demonstration at the same 200 added ones (the camera_plans experiment's arms, the same keys)
  - {name: uniform_200x1, cameras: uniform, demos: 200}
  - {name: stair_50x4, cameras: stair, demos: 50, views_per_demo: 4}
