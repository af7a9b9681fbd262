command: 'python -m sb3_colregs.train --algo tesac --env ColregsNav-v0 --curriculum
  --curriculum-start 3 --seed 1 --hyperparams hyperparams/tesac_demo.yml --log-folder
  logs_c --env-kwargs {"coordination": "role_aware", "observe_manoeuvre":
  true, "reward": {"compliance": "rules"}, "action": "course", "course_scale": "square"}
  --n-timesteps 30000 --learning-starts 1000 --eval-freq 3000 --eval-episodes 5 --save-freq
  3000'
algo: tesac
env: ColregsNav-v0
env_kwargs:
  coordination: role_aware
  observe_manoeuvre: true
  reward:
    compliance: rules
  action: course
  course_scale: square
  scenario: random
  scenario_kwargs:
    max_targets: 3
    route_length:
    - 3000.0
    - 4000.0
    colregs_fraction: 0.5
preset: cpu
encoder: null
seed: 1
n_timesteps: 30000
n_envs: 1
curriculum: true
curriculum_start: 3
load: null
resumed_from: null
save_replay_buffer: false
demo_episodes: 0
demo_controller: route
bc_steps: 0
critic_warmup: 0
bc_alpha: null
bc_labels: executed
bc_loss: nll
dagger_rounds: 0
dagger_episodes: 0
dagger_beta: 0.5
prioritized_replay: true
obs_noise: 0.0
obs_noise_kind: gaussian
obs_noise_model: null
demonstrations: null
hyperparams_file: hyperparams/tesac_demo.yml
model_kwargs:
  learning_rate: 0.0001
  gamma: 0.99
  buffer_size: 300000
  tau: 0.005
  ent_coef: auto_0.01
  batch_size: 64
  learning_starts: 1000
  train_freq: 2
  gradient_steps: 1
  prioritized_replay: true
  target_entropy: -6.0
  policy_kwargs: '{''features_extractor_class'': <class ''sb3_colregs.nn.extractor.TEFeaturesExtractor''>,
    ''features_extractor_kwargs'': {''features_dim'': 64, ''encoder'': ''transformer'',
    ''use_gnn'': True, ''gat_layers'': 2, ''gat_hidden'': 32, ''gat_heads'': 2, ''gat_out'':
    32, ''gat_edge_values'': False, ''d_model'': 32, ''n_layers'': 1, ''ffn'': 64,
    ''n_heads'': 2, ''dropout'': 0.0, ''rule_dim'': 8, ''ego_dim'': 16}, ''net_arch'':
    [64, 64], ''use_sde'': False}'
versions:
  sb3_colregs: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  numpy: 2.4.6
  python: 3.11.7
