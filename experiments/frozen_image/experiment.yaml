description: Success over Θ of the shipped Lift π0s (ACT, BC) as they are and with their image frozen to one frame of D0, paired on the plans runs' held-out scenes; how much of a policy's success comes from the robot's state alone.
script: frozen_image.py
settings:
  config: experiments/plans_lift_act/seed0.yaml
  checkpoint: [checkpoints/lift_act_cpu_faces50, checkpoints/lift_bc_cpu_faces50]
  data: runs/camera_input/data/49fcf73416b6b2fc/view_0_0.hdf5
  out: runs/frozen_image
  json: experiments/frozen_image/results.json
