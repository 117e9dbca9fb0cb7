# ppo_nav.yaml with the STOP gate (agents/src/stop_gate.rs): whether what the gate does for hwm
# it does for the end-to-end baseline as well (configs/experiments/hwm_dev.yaml).
include: ../ppo_nav.yaml
agent: {stop_gate: true}
