description: Camera-blind against camera-aware ACT on Lift at equal data (D0 plus VR-4's views, 200 demos each from its own camera over Θ, 200 from the peer's distribution), trained from scratch, on held-out scenes with a calibration sweep and in randomized scenery; one seed per variant.
script: camera_input.py
settings:
  config: experiments/camera_input/lift_act_seed0.yaml
  out: runs/camera_input
  arm: ["views:77.14,-30;-25.71,0;-77.14,-30;25.71,0", uniform:200x1, peer:200x1]
  camera: [none, plucker]
  noise-deg: [1, 2, 5]
  randomized-scenery: true
  results: experiments/camera_input/results_seed0.json
variants:   # ACT seed 0 is the default; act_seed1, act_seed2; bc (seed 0), bc_seed1, bc_seed2; bc_lr1e-4 (seed 0), bc_lr1e-4_seed1, bc_lr1e-4_seed2
  act_seed1: {config: experiments/camera_input/lift_act_seed1.yaml, results: experiments/camera_input/results_seed1.json}
  act_seed2: {config: experiments/camera_input/lift_act_seed2.yaml, results: experiments/camera_input/results_seed2.json}
  bc:   # the same arms with BC cpu, the paper's family (its ray map joins the image before robomimic's encoder)
    config: experiments/camera_input/lift_bc_seed0.yaml
    results: experiments/camera_input/results_bc_seed0.json
  bc_seed1: {config: experiments/camera_input/lift_bc_seed1.yaml, results: experiments/camera_input/results_bc_seed1.json}
  bc_seed2: {config: experiments/camera_input/lift_bc_seed2.yaml, results: experiments/camera_input/results_bc_seed2.json}
  bc_lr1e-4:   # BC at a tenth of the preset's learning rate, where its image encoder stays alive on several views
    config: experiments/camera_input/lift_bc_lr1e-4_seed0.yaml
    results: experiments/camera_input/results_bc_lr1e-4_seed0.json
  bc_lr1e-4_seed1: {config: experiments/camera_input/lift_bc_lr1e-4_seed1.yaml, results: experiments/camera_input/results_bc_lr1e-4_seed1.json}
  bc_lr1e-4_seed2: {config: experiments/camera_input/lift_bc_lr1e-4_seed2.yaml, results: experiments/camera_input/results_bc_lr1e-4_seed2.json}
