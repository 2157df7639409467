# Point-goal navigation on top of the latent action space (tasks/navigate.py).
# `default` applies to every character; a block named after a character overrides single keys;
# any key can also be passed as a kwarg to gymnasium.make (unknown keys are errors).
# `locomotion` is passed to the low-level LocomotionEnv (configs/env/locomotion.yaml keys).
default:
  episode_seconds: 60.0        # TimeLimit (truncated): 2000 control steps of 0.03 s
  target_distance: [3.0, 8.0]  # a new target lies this far (m) from the character, random direction
  reach_radius: 0.5            # reached when the root (xy) is within this distance (m)
  target_timeout_seconds: 15.0 # a target not reached within this time counts as failed; next one
  progress_weight: 1.0         # reward per metre of distance decrease per step
  reach_bonus: 5.0             # one-off reward for reaching a target
  fall_penalty: 0.0            # subtracted on the step the character falls (terminated)
  action_mode: direction         # the latent action: direction (z = a / |a|) or prior_offset
                                 # (z = normalize(prior mean + offset_scale * a)); latent_controller/wrappers.py
  offset_scale: 0.1              # prior_offset only: latent offset per unit of action
  locomotion: {}
humanoid: {}
chimanoid: {}
ostrich: {}
