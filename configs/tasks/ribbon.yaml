# Follow a ribbon-shaped (figure-eight) closed path (tasks/ribbon.py).
# `default` applies to every character; a block named after a character overrides single keys;
# any key can also be passed as a kwarg to gymnasium.make (unknown keys are errors).
# `locomotion` is passed to the low-level LocomotionEnv (configs/env/locomotion.yaml keys).
default:
  episode_seconds: 60.0          # TimeLimit (truncated)
  shapes: [bernoulli, gerono]    # lemniscate of Bernoulli and/or of Gerono, chosen at random
  size: [3.0, 5.0]               # half-width a (m): the curve spans x in [-a, a]
  orientation: [-0.5, 0.5]       # start tangent relative to the character's initial heading (rad)
  mirror: true                   # randomly mirror the curve (which lobe comes first)
  waypoint_spacing: 0.5          # arc-length spacing of the waypoints (m)
  lookahead: 4                   # next target points in the observation
  search_window: 6               # segments ahead searched when projecting onto the path
  finish_tolerance: 0.25         # lap complete when less than this arc length (m) is left
  progress_weight: 10.0          # reward per metre of arc-length progress
  distance_weight: 0.1           # minus this times the distance (m) to the next target, per step
  deviation_weight: 0.0          # minus this times the lateral deviation (m) from the path, per step: the
                                 # next target is 0.5 m ahead, so walking a loop wide costs little without it
  alive_bonus: 0.1               # per step, so that the distance term never makes falling attractive
  lap_bonus: 10.0                # one-off reward when the lap is complete (terminated)
  fall_penalty: 0.0              # subtracted on the step the character falls (terminated)
  action_mode: direction         # the latent action: direction (z = a / |a|) or prior_offset
                                 # (z = normalize(prior mean + offset_scale * a)); latent_controller/wrappers.py
  offset_scale: 0.1              # prior_offset only: latent offset per unit of action
  locomotion: {}
humanoid:
  deviation_weight: 0.3          # training log 30e: 5 / 5 laps, 0.22-0.30 m off on 2 seeds (0: 0.47-0.67 m)
chimanoid: {}
ostrich: {}
