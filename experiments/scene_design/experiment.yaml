description: Shared against per-view scenes - does the reported interval of success over Θ cover its spread over eight evaluation seeds?
script: scene_design.py
env: {MUJOCO_GL: egl, OMP_NUM_THREADS: 1}
settings:
  policy: [bc=checkpoints/lift_bc_cpu_faces50, act=checkpoints/lift_act_cpu_faces50]
variants:              # the committed units ran as bc and act side by side, then the summary
  bc: {policy: [bc=checkpoints/lift_bc_cpu_faces50]}
  act: {policy: [act=checkpoints/lift_act_cpu_faces50]}
  summary: {summary: true}
