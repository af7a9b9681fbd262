command: 'python -m sb3_colregs.train --algo tesac --env ColregsNav-v0 --curriculum
  --curriculum-start 3 --seed 0 --hyperparams hyperparams/tesac_demo.yml --n-timesteps
  1 --demo-episodes 20 --demo-controller colregs --bc-steps 3000 --critic-warmup 3000
  --bc-alpha 1.0 --learning-starts 1000 --eval-freq 0 --save-freq 0 --log-folder runs/logs_dagger_sac
  --env-kwargs {"coordination": "role_aware", "observe_manoeuvre": true, "reward":
  {"compliance": "rules"}} --dagger-rounds 3 --dagger-episodes 10 --n-timesteps 30000
  --learning-starts 100 --eval-freq 4000 --eval-episodes 5 --save-freq 4000 --bc-alpha
  0.1'
algo: tesac
env: ColregsNav-v0
env_kwargs:
  coordination: role_aware
  observe_manoeuvre: true
  reward:
    compliance: rules
  scenario: random
  scenario_kwargs:
    max_targets: 3
    route_length:
    - 3000.0
    - 4000.0
    colregs_fraction: 0.5
preset: cpu
encoder: null
seed: 0
n_timesteps: 30000
n_envs: 1
curriculum: true
curriculum_start: 3
load: null
resumed_from: null
save_replay_buffer: false
demo_episodes: 20
demo_controller: colregs
bc_steps: 3000
critic_warmup: 3000
bc_alpha: 0.1
demonstrations:
  episodes: 20
  transitions: 16088
  success_rate: 0.95
  extra_transitions: 0
  controller: colregs
  bc_steps: 3000
  bc_loss_first: 1.7741308212280273
  bc_loss_last: -0.9718641984462738
  dagger:
  - round: 1
    beta: 0.5
    episodes: 10
    transitions: 7801
    success_rate: 1.0
    learner_share: 0.49583386745289065
    label_gap:
    - 0.0410744734108448
    - 0.008027361705899239
    bc_loss_last: -2.692578361034393
  - round: 2
    beta: 0.25
    episodes: 10
    transitions: 7885
    success_rate: 1.0
    learner_share: 0.759289790741915
    label_gap:
    - 0.027120916172862053
    - 0.006813886575400829
    bc_loss_last: -1.9139016580581665
  - round: 3
    beta: 0.125
    episodes: 10
    transitions: 8144
    success_rate: 1.0
    learner_share: 0.87463163064833
    label_gap:
    - 0.022257082164287567
    - 0.004464489407837391
    bc_loss_last: -4.002815775871277
  critic_warmup: 3000
  critic_loss_last: 4.3838496899604795
hyperparams_file: hyperparams/tesac_demo.yml
model_kwargs:
  learning_rate: 0.0001
  gamma: 0.99
  buffer_size: 300000
  tau: 0.005
  ent_coef: auto_0.01
  batch_size: 64
  learning_starts: 100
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
  bc_alpha: 0.1
versions:
  sb3_colregs: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  numpy: 2.4.6
  python: 3.11.7
