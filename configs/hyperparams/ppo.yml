# PPO hyperparameters for the FreeMusco tasks, in rl-zoo3 format (top-level keys = env ids).
# Used by `python -m tasks.navigate|ribbon` (tasks/hyperparams.py parses policy_kwargs with a whitelist,
# no eval) and by rl-zoo3 itself:
#   python -m rl_zoo3.train --algo ppo --env FreeMusco/ChimanoidNavigate-v0 --gym-packages freemusco_envs \
#       --conf-file configs/hyperparams/ppo.yml [--env-kwargs checkpoint:"'runs/chimanoid/latest.pt'"]
# Sized for a small CPU machine: PPO runs at ~1 300-1 500 env steps/s on one core (decoder + 15 physics
# steps per env step, updates included), so Navigate's 2e6 steps take ~25 min (the humanoid: 40 / 50
# targets at 1e6, 46 / 50 at 2e6; training log 22e). The action is a 64-d latent projected onto the unit
# sphere, so the policy starts with a moderate std (log_std_init -1 -> 0.37 per dimension).
# Floats with exponents must be tagged !!float (PyYAML reads 3e-4 as a string otherwise).

FreeMusco/ChimanoidNavigate-v0: &navigate
  n_envs: 4
  n_timesteps: !!float 2e6
  policy: 'MlpPolicy'
  normalize: true            # VecNormalize (obs + reward); saved beside the model as vecnormalize.pkl
  n_steps: 512               # per env: 2048 samples per update
  batch_size: 256
  n_epochs: 5
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  vf_coef: 0.5
  max_grad_norm: 0.5
  learning_rate: !!float 3e-4
  clip_range: 0.2
  policy_kwargs: "dict(log_std_init=-1.0, activation_fn=nn.ReLU, net_arch=dict(pi=[256, 256], vf=[256, 256]))"

FreeMusco/HumanoidNavigate-v0:
  <<: *navigate

FreeMusco/OstrichNavigate-v0:
  <<: *navigate

FreeMusco/ChimanoidRibbon-v0: &ribbon
  <<: *navigate
  n_timesteps: !!float 1e6
  gamma: 0.99
  learning_rate: !!float 2e-4

FreeMusco/HumanoidRibbon-v0:
  <<: *ribbon

FreeMusco/OstrichRibbon-v0:
  <<: *ribbon
