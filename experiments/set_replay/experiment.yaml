description: Set strategies replayed on the synthetic set landscapes - which K views should one fine-tune train on?
script: set_replay.py
settings:
  seeds: 20
  sizes: "2,4"
