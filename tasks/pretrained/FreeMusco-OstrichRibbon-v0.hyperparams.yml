env_id: FreeMusco/OstrichRibbon-v0
env_kwargs: {}
hyperparams:
  batch_size: 256
  clip_range: 0.2
  ent_coef: 0.0
  gae_lambda: 0.95
  gamma: 0.99
  learning_rate: 0.0002
  max_grad_norm: 0.5
  n_envs: 4
  n_epochs: 5
  n_steps: 512
  n_timesteps: 1000000.0
  normalize: true
  policy: MlpPolicy
  policy_kwargs: dict(log_std_init=-1.0, activation_fn=nn.ReLU, net_arch=dict(pi=[256,
    256], vf=[256, 256]))
  vf_coef: 0.5
seed: 0
timesteps: 1000000
