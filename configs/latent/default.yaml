# Latent controller training, CPU-sized defaults (one core per process). Every key a config may
# set is listed here; other files name `base: <file>` (merged recursively) and override a few keys.
# An unknown key anywhere is an error. Floats with exponents are written as !!float (PyYAML).

env:
  id: FreeMusco/Humanoid-v0
  character: humanoid        # must match env.unwrapped.character_name; a morphology variant (humanoid@leg=0.9)
                             # is passed to the id as kwargs.character
  kwargs:                    # passed to gymnasium.make (free-form)
    fall_height_fraction: 0.8  # collection ends an episode once the root is 20 % low for 3 steps, so
    fall_patience: 3           # the buffer holds recoverable states, not 10 steps of lying down
                               # (probes and evaluation keep the env's default rule)

seed: 0
device: cpu                  # cpu | cuda
torch_threads: 1             # intra-op threads per process (numpy's OpenBLAS is limited too)
bf16: false                  # bfloat16 autocast for the network updates (MLPs only; geometry fp32)
flush_denormal: true         # flush float32 denormals to zero: on a trained checkpoint they made the fp32 policy
                             # step 10x slower (13.6 s vs 1.35 s per batch-512 minibatch, one core)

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
  unit_prior: true           # prior mean on the unit sphere: a free one grew to norm 44, which silenced the
                             # posterior (the goal) and sigma (training log 4c/4d)
  initial_excitation: 0.05   # output bias at init (null: sigmoid(0) = 0.5). 0.5 everywhere co-contracts,
                             # and the stronger extensors tip the untrained body backward in 0.2 s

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
  horizon: 12                # rollout through the world model (T). The model stays honest over 12 steps
                             # trained on 8-step windows; at 24 the policy exploits its error (training log)
  start_states:
    min_steps_to_terminal: null  # buffer start states need this many recorded steps before their
                                 # segment ends (ControlVAE's feasible index); null = the horizon
    reset_share: 0.25        # share of each batch drawn from fresh reset states (rest pose + noise)
    reset_pool: 256          # reset states generated once per run
  batch: 64
  minibatches: 2
  gamma: 0.95
  grad_clip: 1.0
  state_grad_clip: null      # per-sample clip of the gradient flowing back into each rollout state from later
                             # steps (null: off); the horizon-12 gradient is dominated by a few samples (log §5b)
  sample_latent: true        # z = mu + delta_mu + sigma * eps in the rollouts
  logit_penalty:             # weight x mean relu(|logit| - margin)^2 of the decoder's pre-sigmoid outputs: a
    weight: 0.0              # saturated decoder (logits -20, slope 0) passes no gradient to the goal (log §12)
    margin: 4.0              # |logit| 4: excitation 0.018 / 0.982, sigmoid slope 0.018
  average_tau: 0.0           # > 0: probes, best.pt and controller.pt use a Polyak average of the controller's
                             # weights (average <- (1 - tau) average + tau online per iteration); 0 = off
  start_iteration: 5         # policy updates begin after this many world-model-only iterations
  kl:
    start: 0.009
    end: 0.09
    ramp_iterations: 4000

objective:
  terms:                     # weight and form (averaged | step) of each locomotion term
    vel: {weight: 0.5, form: averaged}   # ControlVAE's balance: velocity 0.5 vs up 3; with vel 1 and
    dir: {weight: 0.5, form: step}       # up 0.5, leaning into a fall toward the goal paid off
    height: {weight: 2.0, form: step}
    up: {weight: 2.0, form: averaged}
    pose: {weight: 0.05, form: averaged}
    energy: {weight: 0.1, form: step}    # scaled by curriculum.energy_factor (0 until it stays up)
  height_target_fraction: 0.95  # one-sided height target = fraction * nominal root height, so a
                             # drop counts from the first centimetres (null: the env's 0.85)
  action_l2: 0.001           # ControlVAE excitation cost: l2 * sum a^2 + l1 * sum |a|
  action_l1: 0.01

value:                       # fall-risk value V(s) ~ gamma^(steps to a fall), fitted on real segments
  enabled: true
  hidden: 256
  layers: 3
  lr: !!float 1e-3
  gamma: 0.97
  batch: 256
  minibatches: 4
  tau: 0.01                  # Polyak rate of the bootstrap target copy
  grad_clip: 1.0
  weight_step: 2.0           # weight of the mean risk over the policy rollout ...
  weight_end: 2.0            # ... and of the risk at its last state

critic:                      # objective critic Q(s, g) ~ discounted per-step cost to go (SHAC-style),
  enabled: false             # fitted on real n-step windows; adds gamma^T Q(s_T, g) / T to the objective
  hidden: 256
  layers: 3
  lr: !!float 1e-3
  nstep: 8
  batch: 256
  minibatches: 4
  tau: 0.01
  grad_clip: 1.0
  weight: 1.0
  warmup_iterations: 0       # fits on real windows at weight 0 before it enters the loss (a fresh critic at
                             # weight 1 lost the stand within 200 iterations: issue 16) ...
  ramp_iterations: 0         # ... then its weight ramps 0 -> weight over this many iterations

curriculum:                  # balance first: speed goals widen, energy weight ramps in, while it stays up
  enabled: true
  speed_start: 0.5           # max speed goal (m/s) at the start (collection and policy rollouts)
  widen_on: falls            # falls: every iteration with falls_ema <= fall_threshold widens by speed_step |
                             # probe: every probe that passes the probe_* bars widens by probe_speed_step
                             # (the standing run's collected falls never met the threshold: issue 16)
  speed_step: 0.02           # falls: widened by this per iteration while falls_ema <= fall_threshold
  energy_step: 0.01          # falls: energy weight factor ramp per such iteration (0 -> 1)
  fall_threshold: 3.0        # falls per 1000 collected steps (3 = one fall per 10 s on average)
  ema: 0.05                  # smoothing of the collected falls per 1000 steps
  probe_stand_up: 0.75       # probe: widen when the stand probe stays up this share of probe.seconds ...
  probe_walk_up: 0.75        # ... and the walk probe too (standing stays in the goal mix: goals.p_stand)
  probe_speed_step: 0.25     # probe: m/s added to speed_max per passing probe
  probe_energy_step: 0.25    # probe: energy weight factor added per passing probe

probe:                       # in-MuJoCo episodes from reset during training (probe/*, best.pt)
  every_minutes: 5.0
  episodes: 4                # per task (stand at 0 m/s, walk at walk_speed)
  seconds: 10.0
  walk_speed: 1.0
  turn_range: 0.0            # rad: > 0 asks each walk episode for a travel direction (faced) of U(-r, r) from
                             # the start heading, judged by the velocity along it; a resumed run whose probe
                             # measure differs forgets its best probe score
  stand_drift_weight: 0.5    # score = time up share (stand + walk) - walk_error_weight x the walk's speed
                             # error - this x the stand's drift (m/s): a stand that wanders off is not a stand
  walk_error_weight: 0.5     # 0.5: standing still through the walk probe scores 1.5, as much as a walk at
                             # 0.2 m/s error that falls at 8 s; a walking stage raises it (2: 0 against 1.2)

goals:                       # goals of the policy rollouts (relative to each start state)
  speed: null                # [lo, hi] m/s; null = the env's goal_ranges.speed
  p_stand: 0.1               # speed 0
  direction_range: 3.14159   # travel direction = start heading + U(-r, r)
  p_independent_facing: 0.2  # facing = U(-pi, pi) from the heading instead of the direction
  energy: null               # [lo, hi] W/kg; null = the env's goal_ranges.energy
  energy_pairs: false        # true: every policy start state and goal twice, energies mirrored about the
                             # range's middle (e and lo + hi - e), the same latent noise: within a pair the
                             # other terms' gradients on the encoder's energy input cancel (training log 22b;
                             # exactly with energy null, the normaliser's mean then being the middle)
  p_rest_posture: 0.5        # posture = rest posture, else a recorded goal posture

collection:
  steps_per_iteration: 1024  # new transitions per iteration
  collector: local           # local: this machine's vector envs | ray: num_workers Ray actors
                             # (pip install -e .[ray]; README "Scale-out on Ray")
  num_envs: 8                # envs stepped together (one process when num_workers = 1; per actor with ray)
  num_workers: 1             # local: > 1 is an AsyncVectorEnv with this many env processes | ray: actors
  ray_address: null          # ray: null = RAY_ADDRESS if set, else a new local Ray | auto | host:port
  overlap: false             # ray: collect the next iteration during the updates (one iteration of
                             # policy lag, logged as collect/policy_lag)
  action_noise: 0.02         # std of N(0, s) added to the excitations. Published: 0.05; at this
                             # policy's mean excitation (~0.15) clipped 0.05-noise added tone that kept the
                             # character up in collection but not in deterministic use (training log 4b)
  prior_prob: 0.4            # per episode / goal: prior instead of posterior
  warmup_steps: 4096         # transitions collected before the first update (iteration 0)

buffer:
  capacity: 50000

logging:
  save_every_minutes: 5.0
  print_every: 10            # iterations between printed summaries (tqdm shows each)
  tensorboard: true
  save_best_state: true      # with each new best probe, also OUT/best_state.pt: the whole training state there,
                             # so a run can go on from its best point (every run so far forgot its stand again)
  keep_best: 4               # also keep the last N bests as OUT/best-ITER.pt (+ best_state-ITER.pt): the short probe
                             # does not always rank two bests as the milestones do (0: only the latest best)
  snapshot_every_minutes: 0  # > 0: also OUT/snapshots/controller-ITER.pt (the judged controller) and state-ITER.pt
                             # (for --resume-from) this often, to judge by the milestones later (runs drift off
                             # their best point whatever the probe says: training log 23d, 24b)
  save_buffer: float16       # replay buffer in latest.pt: false | true (float32) | float16 (half the size);
                             # a resume that refills the buffer by warm-up loses what the run learned
