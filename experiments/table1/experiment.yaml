description: The paper's Table 1 and Table 2 (VR-1, VR-8) at CPU scale, one task's config a variant; summary sets the three side by side.
script: table1.py
settings:              # Lift: runs/lift_cpu_table1, results lift_table1.json
  config: configs/lift_cpu_table1.yaml
variants:
  can: {config: configs/can_cpu_table1.yaml, out: runs/can_cpu_table1}            # can_table1.json
  square: {config: configs/square_cpu_table1.yaml, out: runs/square_cpu_table1}   # square_table1.json
  summary: {summary: true}                                                      # the three tasks side by side
