description: Open loop against closed loop for the NutAssemblySquare ACT π0 of task_pi0, on its first 8 demonstrations.
script: imitation_gap.py
settings:
  task: NutAssemblySquare
  policy: runs/task_pi0/square_act
  data: data/square200/view_0_0.hdf5
  demos: 8
