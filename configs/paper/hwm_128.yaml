# The paper's setting of hwm (section 4.1): 128x128 RGB-D, the truncated ResNet-18 encoder, a
# GRU of 256, minibatches of 64 rows and lr 3e-4; everything else as configs/hwm_nav.yaml.
# For machines with more compute: on this project's 2-core CPU it runs, but slowly
# (docs/measurements-2026-12.md, "The paper's setting").
include: ../hwm_nav.yaml
env:
  nav: {resolution: 128}
agent:
  encoder: {backbone: resnet18_trunc, hidden: 256}
trainer:
  batch_size: 64
  learning_rate: 0.0003
