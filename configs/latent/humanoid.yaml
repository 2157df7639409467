# humanoid: the CPU defaults with this character's env.
base: default.yaml

env:
  id: FreeMusco/Humanoid-v0
  character: humanoid
