description: Fine-tunes that keep π0's view and learn θ (BC cpu π0 on 200 scripted Lift demos); each variant is one results file.
script: finetune.py
settings:              # finetune.json: the preset's fine-tune at five views
  rollouts: 30
  base-rollouts: 50
  workers: 2
variants:
  probe: {probe: true}                                         # finetune_probe.json
  ceiling: {ceiling: true}                                     # finetune_ceiling.json
  epochs6: {workers: 1, epochs: 6}                             # finetune_epochs6.json
  d0share0.25: {workers: 1, base-fraction: 0.25, skip-subset: true}   # finetune_d0share0.25.json
  act: {workers: 1, family: act}                               # finetune_act.json
  act_epochs1: {workers: 1, epochs: 1, skip-subset: true, family: act}   # finetune_act_epochs1.json
