description: Does the search's score predict the held-out score? Shared against per-view scenes, for 8 mounts of the recorded Lift landscape.
script: search_prediction.py
env: {MUJOCO_GL: egl, OMP_NUM_THREADS: 1}
settings:
  out: runs/search_prediction
variants:              # committed: each shard four times (one mount a process), side by side, then the summary
  shard0: {shard: 0/2, mounts: 1}
  shard1: {shard: 1/2, mounts: 1}
  summary: {summary: true}
