description: The plans run's VR-4 fine-tune re-made with fine-tune settings that forget less of π0's default view (a larger share of D0 per batch, one epoch, a lower learning rate), paired with π0 and with VR-4's own fine-tune on the held-out scenes; one seed per variant, run after that seed's plans run in its folder.
script: default_view_kept.py
settings:
  config: experiments/plans_lift_bc/seed0.yaml
  out: runs/plans_lift_bc
  column: vr4
  variant: [base_fraction=0.75, epochs=1, learning_rate=3e-4]
  results: experiments/default_view_kept/results_seed0.json
variants:
  seed1: {config: experiments/plans_lift_bc/seed1.yaml, results: experiments/default_view_kept/results_seed1.json}
  seed2: {config: experiments/plans_lift_bc/seed2.yaml, results: experiments/default_view_kept/results_seed2.json}
  # the camera-per-demonstration plan (uniform over Θ, 200 × 1) instead of VR-4; seed 0's columns are seed0_added's
  uniform_seed0: {config: experiments/plans_lift_bc/seed0_added.yaml, arm: "uniform:200x1", column: null, results: experiments/default_view_kept/results_uniform_seed0.json}
  uniform_seed1: {config: experiments/plans_lift_bc/seed1.yaml, arm: "uniform:200x1", column: null, results: experiments/default_view_kept/results_uniform_seed1.json}
  uniform_seed2: {config: experiments/plans_lift_bc/seed2.yaml, arm: "uniform:200x1", column: null, results: experiments/default_view_kept/results_uniform_seed2.json}
