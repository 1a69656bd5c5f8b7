description: K views for one fine-tune on Lift at CPU scale (Table 2 rows) - set strategies against VR-K and grid-K, in the Lift table's run folder.
script: lift_sets.py
settings:
  config: configs/lift_cpu_sets.yaml
  out: runs/lift_cpu_table1
  only: vr2,grid2,cover2,vset1,vr4,grid4,cover4,vr2_100,grid2_100,vr4_50,grid4_50
