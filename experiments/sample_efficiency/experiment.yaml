description: Sample efficiency of the viewpoint-search strategies on the synthetic success landscapes (median best-so-far over seeds).
script: sample_efficiency.py
settings:
  seeds: 20
  budget: 24
