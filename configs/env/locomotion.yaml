# Locomotion environment settings. `default` applies to every character; a block named after a
# character overrides single keys. Any key can also be passed as a kwarg to gymnasium.make().
default:
  timestep: 0.002            # physics step (s): 500 Hz
  frame_skip: 15             # physics steps per control step: 0.03 s, ~33 Hz
  integrator: Euler          # MuJoCo integrator for build_model: Euler (semi-implicit, joint damping
                             # implicit; ~1.2-1.4x faster mj_step), implicitfast, implicit or RK4
  max_episode_steps: 1000    # TimeLimit for the registered ids (30 s)
  kernels: numba             # energy model + state features per step: numba (compiled) or numpy
  reset_noise_scale: 0.02    # joint-angle noise at reset (rad)
  random_initial_heading: true
  fall_height_fraction: 0.55 # fallen when root height < fraction * nominal root height ...
  fall_patience: 10          # ... for this many consecutive control steps
  target_height_fraction: 0.85  # the one-sided height term wants root height >= fraction * nominal
  energy_scale: 10.0         # W/kg per unit of the scaled energy goal feature
  goal_resample_steps: [60, 160]  # training goals change every 1.8-4.8 s unless the user set one
  goal_ranges:
    speed: [0.0, 4.5]
    energy: [0.0, 30.0]
  goal_sampling:
    p_stand: 0.1
    p_independent_facing: 0.2
    p_random_pose: 0.0
    pose_noise: 0.2
    pose_noise_joints: [hip, knee, ankle]
    pose_joint_share: 1.0      # each listed joint noised with this probability (at least one); 1: all of them
  reward_weights:            # reward = -(sum of weight * per-step term)
    vel: 1.0
    dir: 0.5
    height: 2.0
    up: 0.5
    pose: 0.05
    energy: 0.1
  energy_model:
    slow_twitch_fraction: 0.5
    basal_rate: 1.2          # W/kg
    fiber_length_fraction: 0.25 # optimal fibre length / rest muscle-tendon length (muscle mass)
humanoid: {}
chimanoid:
  fall_height_fraction: 0.5
ostrich:
  goal_ranges:
    speed: [0.0, 4.5]
    energy: [0.0, 30.0]
