description: π0 and each selection of the finished Lift sets run at the default view with 50 rollouts, with Wilson and Newcombe intervals.
script: default_view.py
settings:
  config: configs/lift_cpu_sets.yaml
  out: runs/lift_cpu_table1     # the finished run's folder (the table1 and lift_sets experiments make it)
  rollouts: 50
  name: lift_sets               # names the results file and section
