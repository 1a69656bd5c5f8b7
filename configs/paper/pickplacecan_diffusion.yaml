# The paper's protocol for PickPlaceCan with diffusion (GPU scale): 67 test views × 10 rollouts, q = 8, 4 rounds,
# 50 fine-tune epochs, β = 0.3 (optimizer preset "paper"), against the paper's baselines.
name: paper_pickplacecan_diffusion
task: PickPlaceCan
seed: 0
image_size: 84
render_profile: full     # robosuite's own meshes, as the paper's images (a GPU draws them cheaply)
demos:
  episodes: 200
  seed: 0
policy:
  family: diffusion
  preset: paper
  device: cuda
finetune:
  epochs: 50
evaluation:
  views: grid67
  rollouts: 10
  dynamic: true
  seed: 0
study:
  preset: paper
  n_init: 8
  rounds: 4
  q: 8
compare:
  - {name: grid, strategy: grid}
  - {name: standard, strategy: random}
  - {name: vantage, strategy: vantage}
  - {name: vr1, strategy: vr, vr_views: 1}
  - {name: vr8, strategy: vr, vr_views: 8}
execution:
  executor: ray
  workers: 8
  gpus_per_job: 1
  cpus_per_job: 4
