# Recorded config.yml of the run (logged to another folder, written here as logs/; the loaded checkpoint is
# byte-identical to sb3_colregs/pretrained/tesac_static_cpu.zip).
command: python -m sb3_colregs.train --algo tesac --env ColregsNav-v0 --curriculum
  --curriculum-start 2 --load sb3_colregs/pretrained/tesac_static_cpu.zip --seed 1 --n-timesteps 60000
  --demo-episodes 20 --critic-warmup 2000 --eval-freq 4000 --eval-episodes 10 --save-freq
  4000 --log-folder logs
algo: tesac
env: ColregsNav-v0
env_kwargs:
  scenario: dynamic
preset: cpu
encoder: null
seed: 1
n_timesteps: 60000
n_envs: 1
curriculum: true
curriculum_start: 2
load: sb3_colregs/pretrained/tesac_static_cpu.zip
demo_episodes: 20
bc_steps: 0
critic_warmup: 2000
bc_alpha: null
demonstrations:
  episodes: 20
  transitions: 28838
  success_rate: 1.0
  critic_warmup: 2000
  critic_loss_last: 0.04884402480907738
hyperparams_file: hyperparams/tesac.yml
model_kwargs:
  learning_rate: 0.0003
  gamma: 0.99
  buffer_size: 300000
  tau: 0.005
  ent_coef: auto_0.01
  batch_size: 64
  learning_starts: 2000
  train_freq: 2
  gradient_steps: 1
  prioritized_replay: true
  target_entropy: -6.0
  policy_kwargs: '{''features_extractor_class'': <class ''sb3_colregs.nn.extractor.TEFeaturesExtractor''>,
    ''features_extractor_kwargs'': {''features_dim'': 64, ''encoder'': ''transformer'',
    ''use_gnn'': True, ''gat_layers'': 2, ''gat_hidden'': 32, ''gat_heads'': 2, ''gat_out'':
    32, ''gat_edge_values'': False, ''d_model'': 32, ''n_layers'': 1, ''ffn'': 64,
    ''n_heads'': 2, ''dropout'': 0.0, ''rule_dim'': 8, ''ego_dim'': 16}, ''net_arch'':
    [64, 64]}'
versions:
  sb3_colregs: 0.1.0
  stable_baselines3: 2.9.2
  torch: 2.13.0+cpu
  gymnasium: 1.4.0
  numpy: 2.4.6
  python: 3.11.7
