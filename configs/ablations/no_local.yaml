# Table 2, "w/o Local Dynamic Model": no latent, feasibility or risk prediction, so no eq. 7
# safety terms and no eq. 8 weights; the high level scores nodes by Q_h alone.
include: ../hwm_nav.yaml
# Only the local model reads the target labels; computing them costs env time.
env: {nav: {target_rings: []}}
# The risk shield reads the local model's r̂, so it goes too.
agent: {local_model: false, risk_shield: 0.0}
loss_weights: {reach: null, risk: null, latent: null}
