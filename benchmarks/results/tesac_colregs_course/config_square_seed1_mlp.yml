command: 'python -m sb3_colregs.train --algo tesac --env ColregsNav-v0 --curriculum
  --curriculum-start 3 --seed 1 --hyperparams hyperparams/tesac_demo.yml --log-folder
  logs_abl_mlp --env-kwargs {"coordination": "role_aware", "observe_manoeuvre":
  true, "reward": {"compliance": "rules"}, "action": "course", "course_scale": "square"}
  --n-timesteps 1 --demo-episodes 20 --demo-controller colregs --bc-steps 3000 --critic-warmup
  3000 --bc-alpha 1.0 --learning-starts 1000 --eval-freq 0 --save-freq 0 --dagger-rounds
  3 --dagger-episodes 10 --encoder mlp'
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
encoder: mlp
seed: 1
n_timesteps: 1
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
  bc_loss_first: 1.7437809705734253
  bc_loss_last: -0.9146614646911622
  dagger:
  - round: 1
    beta: 0.5
    episodes: 10
    transitions: 7010
    success_rate: 0.9
    learner_share: 0.5048502139800285
    label_gap:
    - 0.1359279304742813
    - 0.01565658487379551
    bc_loss_last: -1.0751787364482879
  - round: 2
    beta: 0.25
    episodes: 10
    transitions: 8842
    success_rate: 0.8
    learner_share: 0.756503053607781
    label_gap:
    - 0.4247725307941437
    - 0.01314753107726574
    bc_loss_last: -1.1937691390514373
  - round: 3
    beta: 0.125
    episodes: 10
    transitions: 9625
    success_rate: 0.9
    learner_share: 0.8747012987012986
    label_gap:
    - 0.35632094740867615
    - 0.00957427453249693
    bc_loss_last: -1.887537293434143
  critic_warmup: 3000
  critic_loss_last: 4.5180188408493995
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
    ''features_extractor_kwargs'': {''features_dim'': 64, ''encoder'': ''mlp'', ''use_gnn'':
    True, ''gat_layers'': 2, ''gat_hidden'': 32, ''gat_heads'': 2, ''gat_out'': 32,
    ''gat_edge_values'': False, ''d_model'': 32, ''n_layers'': 1, ''ffn'': 64, ''n_heads'':
    2, ''dropout'': 0.0, ''rule_dim'': 8, ''ego_dim'': 16}, ''net_arch'': [64, 64],
    ''use_sde'': False}'
  bc_alpha: 1.0
versions:
  sb3_colregs: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  numpy: 2.4.6
  python: 3.11.7
