# chimanoid: the CPU defaults with this character's env.
base: default.yaml

env:
  id: FreeMusco/Chimanoid-v0
  character: chimanoid
