# Plain-SAC baseline (MLP on the flattened observation window), rl-zoo3 layout, primitives only.
# Read by `python -m sb3_colregs.train --algo sac`.
default: &default
  policy: MlpPolicy
  learning_rate: 0.0003
  buffer_size: 300000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  ent_coef: auto_0.2
  learning_starts: 2000
  train_freq: 1
  gradient_steps: 1
  policy_kwargs: "dict(net_arch=[256, 256])"

ColregsStatic-v0:
  <<: *default
  n_timesteps: 150000

ColregsDynamic-v0:
  <<: *default
  n_timesteps: 300000

ColregsCrossing-v0:
  <<: *default
  n_timesteps: 300000

ColregsImazu-v0:
  <<: *default
  n_timesteps: 300000

ColregsNav-v0:
  <<: *default
  n_timesteps: 300000
