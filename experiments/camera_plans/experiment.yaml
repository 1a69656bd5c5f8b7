description: A camera per demonstration (uniform over Θ, stair order) beside the plans run's VR-4, grid-4 and cover-4 on Lift with BC, at 200 added demonstrations; one seed per variant, run after that seed's plans run in its folder.
script: camera_plans.py
settings:
  config: experiments/plans_lift_bc/seed0.yaml
  out: runs/plans_lift_bc
  arm: [uniform:200x1, stair:50x4]
  results: experiments/camera_plans/results_seed0.json
variants:
  seed1: {config: experiments/plans_lift_bc/seed1.yaml, results: experiments/camera_plans/results_seed1.json}
  seed2: {config: experiments/plans_lift_bc/seed2.yaml, results: experiments/camera_plans/results_seed2.json}
