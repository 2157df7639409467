# Latent controller training, CPU-sized defaults (one core per process). Every key a config may
# set is listed here; other files name `base: <file>` (merged recursively) and override a few keys.
# An unknown key anywhere is an error. Floats with exponents are written as !!float (PyYAML).

env:
  id: FreeMusco/Humanoid-v0
  character: humanoid        # must match env.unwrapped.character_name
  kwargs: {}                 # passed to gymnasium.make (free-form)

seed: 0
device: cpu                  # cpu | cuda
torch_threads: 1             # intra-op threads per process (numpy's OpenBLAS is limited too)
bf16: false                  # bfloat16 autocast for the network updates (MLPs only; geometry fp32)

networks:                    # prior, posterior, decoder
  latent_dim: 64
  sigma: 0.3                 # std of z around mu_prior + delta_mu
  hidden: 256
  prior_layers: 3
  posterior_layers: 3
  decoder_layers: 3
  experts: 6
  gate_hidden: 64
  gate_layers: 2
  min_std: 0.01              # floor of the running std used to normalise state features
  goal_min_std: 0.1          # same for goal features (recorded goal postures barely vary)
  latent_eps: !!float 1e-6   # norm clamp before projecting z onto the unit sphere
  initial_excitation: null   # null: sigmoid(0) = 0.5 at init; a number sets the output bias

world_model:
  hidden: 256
  layers: 4
  lr: !!float 2e-3
  rollout: 8                 # k-step open-loop training rollouts
  batch: 256                 # windows per minibatch
  minibatches: 4             # gradient steps per iteration
  grad_clip: 10.0            # max grad norm (0 = off)
  energy_weight: 1.0         # weight of the energy error (std units) vs the feature error
  min_std: 0.01              # floor of the feature std in inputs and loss
  activation: analytic       # analytic: exact MuJoCo muscle activation dynamics | learned: residual

policy:
  lr: !!float 1e-3           # published: 1e-5 with 8 x 512 rollouts/iteration for 20k iterations; at
                             # this size 1e-4 left the policy unchanged for 70 iterations, 1e-3 did not
  horizon: 32                # rollout through the world model (T)
  batch: 64
  minibatches: 2
  gamma: 0.95
  grad_clip: 1.0
  sample_latent: true        # z = mu + delta_mu + sigma * eps in the rollouts
  start_iteration: 5         # policy updates begin after this many world-model-only iterations
  kl:
    start: 0.009
    end: 0.09
    ramp_iterations: 4000

objective:
  terms:                     # weight and form (averaged | step) of each locomotion term
    vel: {weight: 1.0, form: averaged}
    dir: {weight: 0.5, form: step}
    height: {weight: 2.0, form: step}
    up: {weight: 0.5, form: averaged}
    pose: {weight: 0.05, form: averaged}
    energy: {weight: 0.1, form: step}
  action_l2: 0.001           # ControlVAE excitation cost: l2 * sum a^2 + l1 * sum |a|
  action_l1: 0.01

goals:                       # goals of the policy rollouts (relative to each start state)
  speed: null                # [lo, hi] m/s; null = the env's goal_ranges.speed
  p_stand: 0.1               # speed 0
  direction_range: 3.14159   # travel direction = start heading + U(-r, r)
  p_independent_facing: 0.2  # facing = U(-pi, pi) from the heading instead of the direction
  energy: null               # [lo, hi] W/kg; null = the env's goal_ranges.energy
  p_rest_posture: 0.5        # posture = rest posture, else a recorded goal posture

collection:
  steps_per_iteration: 1024  # new transitions per iteration
  num_envs: 8                # envs stepped together (one process when num_workers = 1)
  num_workers: 1             # > 1: AsyncVectorEnv with this many env processes
  action_noise: 0.05         # std of N(0, s) added to the excitations
  prior_prob: 0.4            # per episode / goal: prior instead of posterior
  warmup_steps: 4096         # transitions collected before the first update (iteration 0)

buffer:
  capacity: 50000

logging:
  save_every_minutes: 5.0
  print_every: 10            # iterations between printed summaries (tqdm shows each)
  tensorboard: true
  save_buffer: false         # include the replay buffer in latest.pt (capacity x state size x 4 bytes)
