# TE-SAC hyperparameters for training from route-following demonstrations
# (docs/results.md "Training TE-SAC on the 2-core machine"):
# hyperparams/tesac.yml with learning_rate 1e-4 instead of SB3's 3e-4. With --demo-episodes/--bc-steps/--bc-alpha
# the actor starts as a good cloned policy; at 3e-4 SAC's first updates moved it off the demonstrations faster
# than the critic learned (runs 6 and 7 in docs/results.md), at 1e-4 it improves on them.
# Used as: python -m sb3_colregs.train --algo tesac --hyperparams hyperparams/tesac_demo.yml ...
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
  learning_rate: 0.0001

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
