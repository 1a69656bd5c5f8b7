description: The plan search replayed on the synthetic set landscapes - does searching whole K-view plans beat a random plan, a space-filling one and the covering set?
script: plan_replay.py
settings:
  seeds: 20
  sizes: "2,4"
