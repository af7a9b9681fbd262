command: 'python -m sb3_colregs.train --algo tesac --env ColregsNav-v0 --curriculum
  --curriculum-start 3 --seed 1 --hyperparams hyperparams/tesac_demo.yml --demo-controller
  colregs --log-folder logs_a --env-kwargs {"coordination": "role_aware",
  "observe_manoeuvre": true, "reward": {"compliance": "rules"}, "action": "course",
  "course_scale": "square"} --n-timesteps 30000 --demo-episodes 20 --bc-steps 3000
  --critic-warmup 3000 --bc-alpha 1.0 --dagger-rounds 3 --dagger-episodes 10 --learning-starts
  100 --eval-freq 3000 --eval-episodes 5 --save-freq 3000'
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
demo_episodes: 20
demo_controller: colregs
bc_steps: 3000
critic_warmup: 3000
bc_alpha: 1.0
bc_labels: executed
bc_loss: nll
dagger_rounds: 3
dagger_episodes: 10
dagger_beta: 0.5
prioritized_replay: true
obs_noise: 0.0
obs_noise_kind: gaussian
obs_noise_model: null
demonstrations:
  episodes: 20
  transitions: 16430
  success_rate: 0.9
  extra_transitions: 0
  controller: colregs
  bc_steps: 3000
  bc_loss_first: 1.5862302780151367
  bc_loss_last: -0.9967796075344085
  dagger:
  - round: 1
    beta: 0.5
    episodes: 10
    transitions: 7063
    success_rate: 0.9
    learner_share: 0.5054509415262636
    label_gap:
    - 0.09635607898235321
    - 0.016809234395623207
    bc_loss_last: -1.373226375579834
  - round: 2
    beta: 0.25
    episodes: 10
    transitions: 7893
    success_rate: 1.0
    learner_share: 0.7566197896870644
    label_gap:
    - 0.09716777503490448
    - 0.01108946930617094
    bc_loss_last: -2.6990915060043337
  - round: 3
    beta: 0.125
    episodes: 10
    transitions: 9015
    success_rate: 0.9
    learner_share: 0.8764281752634498
    label_gap:
    - 0.26098567247390747
    - 0.009851183742284775
    bc_loss_last: -3.319001431465149
  critic_warmup: 3000
  critic_loss_last: 4.772650325596333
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
  bc_alpha: 1.0
versions:
  sb3_colregs: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  numpy: 2.4.6
  python: 3.11.7
