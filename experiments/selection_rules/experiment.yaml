description: The final choice of a study, best observed against the GP's posterior mean, replayed on the recorded Lift landscape.
script: selection_rules.py
settings:
  landscape: landscapes/lift_bc_cpu.json
  seeds: 20
  budget: 12
