# rl-zoo3 hyperparameters of PPO for every nocgym env id, generated from
# nocgym/rl/hyperparams/ppo.toml by `python -m nocgym.rl.zoo`: edit the TOML file,
# then regenerate. Train with:
#   python -m rl_zoo3.train --algo ppo --env nocgym/Joint-v0 --gym-packages nocgym \
#       --conf-file nocgym/rl/hyperparams/ppo.yml
nocgym/ANYmal-SquatJump-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/ANYmal-Stand-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/ANYmal-Trot-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/Ballbot-Balance-v0:
  n_timesteps: 3000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
    position_weight: 4.0
    yaw_weight: 1.0
  n_steps: 64
  batch_size: 2048
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.998
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/Ballbot-FigureEight-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/Ballbot-GoTo-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/Ballbot-Joystick-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/Fiducial-Localization-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/Hexrotor-FiducialHover-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/Hexrotor-GoTo-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/Hexrotor-Hover-v0:
  n_timesteps: 1500000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-1.0)
  env_wrapper:
  - nocgym.rl.wrappers.Observed:
      observer: autopilot
  - nocgym.rl.wrappers.UnitActions
  - nocgym.rl.wrappers.ActionRepeat:
      n: 4
  env_kwargs:
    profile: nominal
    position_weight: 4.0
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.98
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/Hexrotor-TwoWindow-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/Hexrotor-Window-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/HyQ-SquatJump-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/HyQ-Stand-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/HyQ-Trot-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/HyQ-WalkTo-v0:
  n_timesteps: 2000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-0.5)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.99
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
nocgym/Joint-v0:
  n_timesteps: 1000000
  n_envs: 128
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: true
  policy_kwargs: dict(net_arch=[64, 64], activation_fn=nn.Tanh, log_std_init=-2.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  n_steps: 32
  batch_size: 1024
  n_epochs: 5
  learning_rate: 0.0003
  gamma: 0.995
  gae_lambda: 0.95
  clip_range: 0.2
  ent_coef: 0.0
  use_sde: true
  sde_sample_freq: 16
