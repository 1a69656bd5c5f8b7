description: π0 for PickPlaceCan and NutAssemblySquare at CPU scale - does a family reach the gate (70% / 50% at the default view)?
script: task_pi0.py
settings:              # every committed row is one of these commands; each merges into task_pi0.json
  task: PickPlaceCan
  family: act
  episodes: 200
  rollouts: 50
variants:
  can_bc: {family: bc}
  can_bf16: {set: [precision=bf16], label: bf16}
  can_bf16_30epochs: {set: [epochs=30], label: "bf16, 30 epochs", continue-from: runs/task_pi0/can_act-bf16, demo-starts: 8}
  can_no_ensemble: {acting: [temporal_ensemble=false]}
  can400_8epochs: {episodes: 400, set: [epochs=8], label: 8 epochs, demo-starts: 8}
  can400_16epochs: {episodes: 400, set: [epochs=16], label: 16 epochs, continue-from: runs/task_pi0/can400_act-8_epochs, demo-starts: 8, eval-seeds: "0,1"}
  square: {task: NutAssemblySquare, demo-starts: 8}
  square_30epochs: {task: NutAssemblySquare, set: [epochs=30], label: 30 epochs, continue-from: runs/task_pi0/square_act}
  square_token_grid7_bf16: {task: NutAssemblySquare, set: [token_grid=7, precision=bf16], label: "token_grid 7, bf16", demo-starts: 8}
  square_dart: {task: NutAssemblySquare, demo-starts: 8, action-noise: 0.2}
  square_dart_crop: {task: NutAssemblySquare, set: [crop_fraction=0.9], label: "crop 0.9 (76 px windows)", action-noise: 0.2}
  square_dart_25epochs: {task: NutAssemblySquare, set: [epochs=25], label: 25 epochs, continue-from: runs/task_pi0/square_act-dart0.2, demo-starts: 8, action-noise: 0.2, eval-seeds: "0,1"}
  square_dart_30epochs: {task: NutAssemblySquare, set: [epochs=30], label: 30 epochs, continue-from: runs/task_pi0/square_act-25_epochs-dart0.2, demo-starts: 8, action-noise: 0.2, eval-seeds: "0,1"}
