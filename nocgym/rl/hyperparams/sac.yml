# rl-zoo3 hyperparameters of SAC for every nocgym env id, generated from
# nocgym/rl/hyperparams/sac.toml by `python -m nocgym.rl.zoo`: edit the TOML file,
# then regenerate. Train with:
#   python -m rl_zoo3.train --algo sac --env nocgym/Joint-v0 --gym-packages nocgym \
#       --conf-file nocgym/rl/hyperparams/sac.yml
nocgym/ANYmal-SquatJump-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/ANYmal-Stand-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/ANYmal-Trot-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/Ballbot-Balance-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/Ballbot-FigureEight-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/Ballbot-GoTo-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/Ballbot-Joystick-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/Fiducial-Localization-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/Hexrotor-FiducialHover-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/Hexrotor-GoTo-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/Hexrotor-Hover-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/Hexrotor-TwoWindow-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/Hexrotor-Window-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/HyQ-SquatJump-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/HyQ-Stand-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/HyQ-Trot-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/HyQ-WalkTo-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.99
  tau: 0.005
nocgym/Joint-v0:
  n_timesteps: 500000
  n_envs: 2
  policy: MlpPolicy
  normalize:
    norm_obs: true
    norm_reward: false
  policy_kwargs: dict(net_arch=[256, 256], activation_fn=nn.ReLU, log_std_init=-3.0)
  env_wrapper: nocgym.rl.wrappers.UnitActions
  env_kwargs:
    profile: nominal
  learning_rate: 0.001
  buffer_size: 500000
  learning_starts: 5000
  batch_size: 256
  train_freq: 1
  gradient_steps: 2
  gamma: 0.995
  tau: 0.005
