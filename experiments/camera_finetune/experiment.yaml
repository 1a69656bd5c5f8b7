description: Camera-aware against camera-blind fine-tunes of the same camera-blind BC π0 on the same data (the plans run's VR-4 column and its 200 demonstrations each from its own uniform view), the aware one started from π0 with the ray map's input at zero; paired on the held-out scenes, one seed per variant.
script: ../default_view_kept/default_view_kept.py
settings:
  config: experiments/plans_lift_bc/seed0.yaml
  out: runs/plans_lift_bc
  column: vr4
  variant: [camera=plucker]
  results: experiments/camera_finetune/results_vr4_seed0.json
variants:   # vr4 seed 0 is the default; vr4_seed1, vr4_seed2; uniform_seed0–2 (the camera-per-demonstration plan)
  vr4_seed1: {config: experiments/plans_lift_bc/seed1.yaml, results: experiments/camera_finetune/results_vr4_seed1.json}
  vr4_seed2: {config: experiments/plans_lift_bc/seed2.yaml, results: experiments/camera_finetune/results_vr4_seed2.json}
  uniform_seed0: {config: experiments/plans_lift_bc/seed0_added.yaml, arm: "uniform:200x1", column: null, results: experiments/camera_finetune/results_uniform_seed0.json}
  uniform_seed1: {config: experiments/plans_lift_bc/seed1.yaml, arm: "uniform:200x1", column: null, results: experiments/camera_finetune/results_uniform_seed1.json}
  uniform_seed2: {config: experiments/plans_lift_bc/seed2.yaml, arm: "uniform:200x1", column: null, results: experiments/camera_finetune/results_uniform_seed2.json}
