# nav_dense.yaml with sensor and actuation noise: depth 2 % (multiplicative), turns and forward
# steps ±5 % (SD of the executed share), and a pose drift of 1 cm per step (random walk of the
# believed position, from zero each episode) in the `pose` and `goal` observations. Labels and
# metrics stay ground truth.
include: nav_dense.yaml
env:
  nav:
    noise:
      depth_sd: 0.02
      pose_sd: 0.01
      turn_sd: 0.05
      forward_sd: 0.05
