description: Does a family reproduce its own demonstrations? π0 trained on a few scripted Lift demos, run from their initial states.
script: memorize.py
settings:
  families: act,diffusion,bc,bc_transformer,bc_rnn,bcq
variants:              # each adds its rows to memorize.json
  batch32: {families: "bc,bc_transformer", overrides: {batch_size: 32}}
  ddim_unnormalized: {families: diffusion, overrides: {sampler: ddim, action_normalization: none}}
  samplers: {families: diffusion, preset: cpu, demos: 10, size: 84, steps: 1500, samplers: "ddpm,ddim"}
