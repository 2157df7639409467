# Named segment groups for morphology variants (issue 18's morphology sweep). A variant is a character
# name with scales after an '@', e.g. `humanoid@leg=0.9`: every bone of the group (and its mirror twin)
# gets 0.9 of its length (freemusco_envs/characters/morphology.py). A bone name works as a key too
# (`humanoid@shank_r=1.1`). Only bones with exactly one child bone have a length (origin → child).
# The character YAMLs themselves stay untouched: their content hash is what the shipped controllers
# were trained on.
humanoid:
  leg: [thigh_r, shank_r]
chimanoid:
  leg: [thigh_r, shank_r]
ostrich:
  leg: [femur_r, tibiotarsus_r, tarsometatarsus_r]
