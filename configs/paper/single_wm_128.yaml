# single_wm in the paper's setting, as configs/paper/hwm_128.yaml sets it for hwm: 128x128 RGB-D,
# the truncated ResNet-18, a GRU of 256, minibatches of 64 rows, lr 3e-4.
include: ../baselines/single_wm.yaml
env:
  nav: {resolution: 128}
agent:
  encoder: {backbone: resnet18_trunc, hidden: 256}
trainer:
  batch_size: 64
  learning_rate: 0.0003
