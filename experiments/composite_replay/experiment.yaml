description: Scalar against composite Vantage, random and grid, replayed on the synthetic per-view landscapes and the three recorded ones; the true J of each final selection.
script: composite_replay.py
settings:
  recorded: landscapes/lift_bc_cpu_v2.json,landscapes/can_act_cpu.json,landscapes/square_act_cpu.json
