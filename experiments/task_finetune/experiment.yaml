description: How long must a task π0's fine-tune on D0 ∪ Dθ be? PickPlaceCan's ACT π0 fine-tuned for 1, 2 and 3 epochs at a far mount.
script: task_finetune.py
settings:
  pi0: checkpoints/can400_act_cpu_16epochs
  task: PickPlaceCan
  view: "77.14,30"
  epochs: "1,2,3"
variants:
  d0share0.25: {epochs: 1, base-fraction: 0.25}   # 1 epoch with D0 a quarter of each batch
