# TE-SAC hyperparameters, rl-zoo3 layout: one entry per env id, primitives only.
# Read by `python -m sb3_colregs.train --algo tesac`. Keys:
#   preset         extractor + SAC sizes from sb3_colregs.nn.presets ("cpu" or "paper"); `--preset` overrides it
#   n_timesteps    default training budget; `--n-timesteps` overrides it
#   n_envs         default number of envs;  `--n-envs` overrides it
#   everything else is passed to TESAC (stable_baselines3.SAC arguments plus the PER ones) and overrides the
#   preset's value. rl-zoo3 itself cannot name our extractor class in YAML: use zoo_configs/tesac.py there.
default: &default
  preset: cpu
  policy: MultiInputPolicy
  learning_starts: 2000
  # One gradient step per 2 env steps: the cpu preset runs ~29 gradient steps/s on 2 cores, the env
  # ~1,000+ steps/s, so this balances the two (the paper's preset on a GPU can use 1/1).
  train_freq: 2
  gradient_steps: 1
  prioritized_replay: true
  # The own-ship USV reaches its 15 deg/s turn-rate cap from ~6 deg of rudder. SAC's default target entropy
  # (-dim A = -2) keeps the policy's rudder noise near +-10 deg, under which a stochastic policy cannot hold a
  # course at all and training settles on spinning in place. A target of -6 (rudder noise well below 1 deg once
  # tuned) and a small initial entropy coefficient let it learn to hold and change course.
  target_entropy: -6.0
  ent_coef: auto_0.01

ColregsStatic-v0:
  <<: *default
  n_timesteps: 120000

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
