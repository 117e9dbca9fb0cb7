//! Gradient clipping by one global norm over all parameters (burn's `GradientClipping::Norm`
//! clips each tensor separately, which is not what PPO does).

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::prelude::*;

struct SquaredNorm<'a> {
    grads: &'a GradientsParams,
    total: f64,
}

impl ModuleVisitor for SquaredNorm<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.get::<D>(param.id) {
            // On the CPU backend reading the values is cheaper than two tensor ops and a sync.
            let data = g.into_data().convert::<f32>();
            self.total += data
                .as_slice::<f32>()
                .expect("f32")
                .iter()
                .map(|&x| (x as f64) * (x as f64))
                .sum::<f64>();
        }
    }
}

struct Scale<'a> {
    grads: &'a mut GradientsParams,
    factor: f32,
}

impl ModuleVisitor for Scale<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.remove::<D>(param.id) {
            self.grads.register::<D>(param.id, g * self.factor);
        }
    }
}

/// Scale all gradients so that their joint L2 norm is at most `max_norm` (as torch's
/// `clip_grad_norm_`). Returns the gradients and the norm before clipping.
pub fn clip_global_norm<M: Module>(
    module: &M,
    mut grads: GradientsParams,
    max_norm: f64,
) -> (GradientsParams, f64) {
    let mut norm = SquaredNorm {
        grads: &grads,
        total: 0.0,
    };
    module.visit(&mut norm);
    let norm = norm.total.sqrt();
    let factor = max_norm / (norm + 1e-6);
    if factor < 1.0 {
        module.visit(&mut Scale {
            grads: &mut grads,
            factor: factor as f32,
        });
    }
    (grads, norm)
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::LinearConfig;
    use hwmrl_agents::tensor::to_vec;

    #[test]
    fn clips_the_joint_norm_not_each_tensor() {
        let device = Device::flex().autodiff();
        let layer = LinearConfig::new(3, 2).init(&device);
        let x = Tensor::<2>::from_floats([[1.0, 2.0, 3.0]], &device);
        let loss = layer.forward(x).sum() * 10.0;
        let grads = GradientsParams::from_grads(loss.backward(), &layer);
        let (grads, before) = clip_global_norm(&layer, grads, 1.0);
        // d/dW = 10·x per output, d/db = 10: norm = 10·sqrt(2·14 + 2).
        assert!((before - 10.0 * 30f64.sqrt()).abs() < 1e-3, "{before}");
        let mut after = SquaredNorm {
            grads: &grads,
            total: 0.0,
        };
        layer.visit(&mut after);
        assert!((after.total.sqrt() - 1.0).abs() < 1e-4);
        let w = to_vec(grads.get::<2>(layer.weight.id).unwrap());
        let b = to_vec(grads.get::<1>(layer.bias.as_ref().unwrap().id).unwrap());
        // The ratio between tensors is kept (per-tensor clipping would not keep it).
        assert!((w[0] / b[0] - 1.0).abs() < 1e-5);
    }
}
