# Recorded config.yml of the run (logged to another folder, written here as logs/).
command: python -m sb3_colregs.train --algo tesac --env ColregsStatic-v0 --seed 0
  --n-timesteps 40000 --demo-episodes 20 --bc-steps 3000 --critic-warmup 3000 --bc-alpha
  1.0 --learning-starts 100 --eval-freq 2000 --eval-episodes 10 --save-freq 2000 --hyperparams
  hyperparams/tesac_demo.yml --log-folder logs
algo: tesac
env: ColregsStatic-v0
env_kwargs: {}
preset: cpu
encoder: null
seed: 0
n_timesteps: 40000
n_envs: 1
curriculum: false
curriculum_start: 1
load: null
demo_episodes: 20
bc_steps: 3000
critic_warmup: 3000
bc_alpha: 1.0
demonstrations:
  episodes: 20
  transitions: 28662
  success_rate: 1.0
  bc_steps: 3000
  bc_loss_first: 1.8881443738937378
  bc_loss_last: -1.0225014448165894
  critic_warmup: 3000
  critic_loss_last: 0.022906065685674548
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
