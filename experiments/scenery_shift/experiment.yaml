description: The shipped ACT π0 (trained in robosuite's fixed arena) at the default view in the fixed arena and in randomized scenery, 30 rollouts on the same scenes, and the paired difference; one seed, a probe.
script: scenery_shift.py
settings:
  rollouts: 30
  seed: 1
  envs: 6
