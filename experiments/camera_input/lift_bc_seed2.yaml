# Camera-blind against camera-aware BC on Lift (training seed 2 of 0, 1, 2): each arm trains a policy from
# scratch on D0 (the 200 scripted demonstrations at the default view) plus 200 rendered by a collection plan, and
# is evaluated on the plans experiment's held-out scenes (seed 1: the 26-view subset x 4, the six moving paths x 4,
# the default view x 50). experiments/camera_input/README.md.
name: camera_input_lift_bc_seed2
task: Lift
seed: 2
image_size: 84
render_profile: faces50
demos:
  episodes: 200
  seed: 0
  per_view: 50
policy:
  family: bc
  preset: cpu
evaluation:
  views: -90,-30;-45,-30;0,-30;45,-30;90,-30;-90,-15;-30,-15;0,-15;30,-15;90,-15;-90,0;-45,0;0,0;45,0;90,0;-90,15;-45,15;0,15;45,15;90,15;-90,30;-45,30;0,30;45,30;90,30;0,-45
  rollouts: 4
  envs: 8
  final_rollouts: 4
  final_default_rollouts: 50
  final_seed: 1
  dynamic: true
  seed: 0
study:
  seed: 0
  n_init: 4
  rounds: 1
  q: 4
