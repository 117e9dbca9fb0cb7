seed: 1
env:
  id: nav
  num_envs: 16
  threads: 2
  nav:
    family: apartment
    split: train
    scene_file: null
    episodes_per_scene: 4
    resolution: 32
    hfov_degrees: 90.0
    camera_height: 0.88
    depth_min: 0.1
    depth_max: 5.0
    observations:
      rgb: true
      depth: true
      pose: true
      prev_action: true
      goal: true
      alert: true
      obstacles: true
      privileged: false
    turn_degrees: 10.0
    forward_step: 0.25
    step_seconds: 0.25
    robot_radius: 0.18
    robot_height: 0.88
    allow_sliding: true
    success_distance: 0.36
    max_steps: 500
    geodesic_min: 1.0
    geodesic_max: 12.0
    grid_resolution: 0.1
    obstacles:
      preset: static
      count: null
      speed_min: null
      speed_max: null
      radius: null
      pattern_weights: null
      yield_gap: null
    obstacle_spawn_clearance: 1.0
    alert_radius: 1.0
    sensing_range: 3.0
    k_nearest: 4
    publish_every: 2
    publish_latency: 0
    publish_drop: 0.0
    reach_distance: 1.0
    reach_budget_steps: 8
    reach_with_obstacles: true
    contact_distance: 0.02
    psc_radius: 0.5
    risk_k: 5
    risk_tau_d: 0.3
    target_rings:
    - 0.5
    - 1.0
    - 2.0
    local_map:
      cells: 0
      cell: 0.1
    reward:
      success_bonus: 2.5
      slack: -0.01
      progress: 1.0
      moving_contact_penalty: 0.25
      static_contact_penalty: 0.0
      failed_stop_penalty: 1.0
    noise:
      depth_sd: 0.0
      pose_sd: 0.0
      turn_sd: 0.0
      forward_sd: 0.0
agent:
  name: hwm
  encoder:
    backbone: small_cnn
    mlp: 256
    embed: 32
    hidden: 128
    alert: true
    tracks:
      enabled: true
      hidden: 32
  global_model: true
  local_model: true
  safety_aggregation: true
  num_categories: 16
  sem_grid: 4
  max_nodes: 24
  d_node: 1.0
  reach_radius: 0.5
  gat_hidden: 64
  gat_out: 64
  history: 4
  horizon: 5
  local_hidden: 128
  tau_d: 0.3
  local_range: 2.0
  high_period: 10
  blocked_below: 0.2
  prune_candidates: false
  low_reads_local_state: false
  high_detach: false
  risk_shield: 2.0
  risk_shield_relative: false
  risk_block: 0.98
  risk_patience: 12
  stop_gate: false
  goal_bias: 0.0
  adapt: surprise
  alpha0: 1.0
  beta0: 1.0
  alpha_range:
  - 0.0
  - 5.0
  beta_range:
  - 0.0
  - 5.0
  eta_alpha: 0.02
  eta_beta: 0.02
  eta: 0.5
  error_rate: 0.05
  action_prior:
  - 0.005
  - 0.345
  - 0.325
  - 0.325
trainer:
  total_steps: 3000000
  n_steps: 64
  batch_size: 256
  n_epochs: 1
  gamma: 0.99
  gae_lambda: 0.95
  learning_rate: 0.0004
  lr_schedule: constant
  clip_range: 0.2
  clip_schedule: constant
  clip_range_vf: null
  ent_coef: 0.03
  head_ent_coef:
    high: 0.0
  ent_schedule: linear
  vf_coef: 0.5
  max_grad_norm: 0.5
  target_kl: null
  normalize_advantage: true
  adam_eps: 0.00001
  seq_len: 16
  checkpoint_every: 20
  keep_checkpoints: 3
  stats_window: 100
curriculum:
  stages:
  - name: static
    env:
      nav:
        obstacles:
          preset: static
    until:
      success_rate: 0.6
      window: 100
  - name: mild
    env:
      nav:
        obstacles:
          preset: mild
    until:
      success_rate: 0.6
      window: 100
  - name: dense
    env:
      nav:
        obstacles:
          preset: dense
    until: null
loss_weights:
  cons: 0.0
  latent: 0.1
  reach: 0.5
  risk: 0.5
  sem: 0.1
logging:
  tensorboard: true
  log_every: 1
  progress: auto
validation:
  every_steps: 150000
  episodes: 100
  seed: 0
  scenarios:
  - dense
  - stage
