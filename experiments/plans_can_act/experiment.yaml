description: Collection plans at equal demonstrations on PickPlaceCan with ACT over three seeds (VR-4, a uniform camera per demonstration, stair order, vantage_cover K = 4), one vantage run with seeds and VR-4 as the reference.
run: plans.yaml
settings:
  only: vr4,uniform_200x1,stair_50x4   # the cheap columns first; cover4 (9 fine-tunes a seed) with --set only=null
