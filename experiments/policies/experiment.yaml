description: π0 for Lift (BC cpu preset on 200 scripted demos) and its success at (0, 0), and every family's training speed on the same data.
script: policies.py
settings:
  rollouts: 50
  demos: 200
  speed-steps: 30
