description: Can each family solve Lift? π0 of every family (cpu preset) on the 200 scripted Lift demos, evaluated at (0, 0) and over the 26-view subset.
script: capability.py
settings:
  rollouts: 50          # at (0, 0); the 26-view subset gets 2 each
variants:               # the preset changes probed (the results file's "probes"; a change needs its label)
  act_bf16: {families: act, set: [precision=bf16], label: bf16}
  bc_bf16: {families: bc, set: [precision=bf16], label: bf16}
  bct_lr_crop: {families: bc_transformer, set: [learning_rate=1e-3, crop=76], label: "lr 1e-3, 76 px crops (BC cpu settings)"}
  diffusion_lr_epochs: {families: diffusion, set: [learning_rate=1e-3, epochs=30], label: "lr 1e-3, 30 epochs"}
