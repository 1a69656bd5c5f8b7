# lift_bc_seed1.yaml at a tenth of the cpu preset's learning rate (1e-4): at the preset's 1e-3, BC trained from
# scratch on D0 plus several views loses its image encoder (every image feature constant by step 1,500; the
# encoder probe in experiments/camera_input/README.md), at 1e-4 it keeps it. Same data, scenes and evaluation.
name: camera_input_lift_bc_lr1e-4_seed1
task: Lift
seed: 1
image_size: 84
render_profile: faces50
demos:
  episodes: 200
  seed: 0
  per_view: 50
policy:
  family: bc
  preset: cpu
  overrides:
    learning_rate: 1.0e-4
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
