env:
  id: FreeMusco/Humanoid-v0
  character: humanoid
  kwargs:
    fall_height_fraction: 0.8
    fall_patience: 3
seed: 0
device: cpu
torch_threads: 1
bf16: false
flush_denormal: true
networks:
  latent_dim: 64
  sigma: 0.05
  hidden: 256
  prior_layers: 3
  posterior_layers: 3
  decoder_layers: 3
  experts: 6
  gate_hidden: 64
  gate_layers: 2
  min_std: 0.01
  goal_min_std: 0.1
  latent_eps: 1.0e-06
  unit_prior: true
  initial_excitation: 0.05
world_model:
  hidden: 256
  layers: 4
  lr: 0.002
  rollout: 8
  batch: 256
  minibatches: 4
  grad_clip: 10.0
  energy_weight: 1.0
  min_std: 0.01
  activation: analytic
policy:
  lr: 0.001
  horizon: 24
  start_states:
    min_steps_to_terminal: null
    reset_share: 0.25
    reset_pool: 256
  batch: 64
  minibatches: 2
  gamma: 0.95
  grad_clip: 1.0
  state_grad_clip: 0.5
  sample_latent: true
  logit_penalty:
    weight: 0.0
    margin: 4.0
  average_tau: 0.01
  start_iteration: 5
  kl:
    start: 0.00025
    end: 0.0025
    ramp_iterations: 4000
objective:
  terms:
    vel:
      weight: 3.0
      form: averaged
    dir:
      weight: 0.5
      form: step
    height:
      weight: 2.0
      form: step
    up:
      weight: 2.0
      form: averaged
    pose:
      weight: 0.05
      form: averaged
    energy:
      weight: 0.5
      form: step
  height_target_fraction: 0.95
  action_l2: 0.001
  action_l1: 0.01
value:
  enabled: true
  hidden: 256
  layers: 3
  lr: 0.001
  gamma: 0.97
  batch: 256
  minibatches: 4
  tau: 0.01
  grad_clip: 1.0
  weight_step: 2.0
  weight_end: 2.0
critic:
  enabled: false
  hidden: 256
  layers: 3
  lr: 0.001
  nstep: 8
  batch: 256
  minibatches: 4
  tau: 0.01
  grad_clip: 1.0
  weight: 1.0
  warmup_iterations: 0
  ramp_iterations: 0
curriculum:
  enabled: true
  speed_start: 0.5
  widen_on: falls
  speed_step: 0.02
  energy_step: 0.01
  fall_threshold: 1000
  ema: 0.05
  probe_stand_up: 0.75
  probe_walk_up: 0.75
  probe_speed_step: 0.25
  probe_energy_step: 0.25
probe:
  every_minutes: 4
  episodes: 4
  seconds: 10.0
  walk_speed: 1.5
  turn_range: 1.5
  stand_drift_weight: 0.5
  walk_error_weight: 0.5
goals:
  speed:
  - 0
  - 2.0
  p_stand: 0.2
  direction_range: 1.5
  p_independent_facing: 0.2
  energy: null
  energy_pairs: false
  p_rest_posture: 0.5
collection:
  steps_per_iteration: 1024
  collector: local
  num_envs: 8
  num_workers: 1
  ray_address: null
  overlap: false
  action_noise: 0.02
  prior_prob: 0.4
  warmup_steps: 4096
buffer:
  capacity: 50000
logging:
  save_every_minutes: 5.0
  print_every: 10
  tensorboard: true
  save_best_state: true
  keep_best: 4
  save_buffer: float16
