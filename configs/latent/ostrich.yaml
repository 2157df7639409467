# ostrich: the CPU defaults with this character's env.
base: default.yaml

env:
  id: FreeMusco/Ostrich-v0
  character: ostrich
