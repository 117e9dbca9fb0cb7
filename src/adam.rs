//! Adam exactly as burn's (and torch's) `Adam`, updating each parameter in one pass over its
//! values instead of thirteen tensor ops. On small networks (CartPole's 64-64 MLPs take 7,800
//! steps in 100k env steps) the per-op dispatch, not the arithmetic, is what those ops cost.
//! The state is burn's own [`AdamState`], so checkpoints are the same as with burn's Adam.

use burn::optim::{AdamState, AdaptiveMomentumState, LearningRate, ModuleOptimizer, Optimizer};
use burn::prelude::*;
use burn::tensor::TensorData;
use hwmrl_agents::tensor::to_vec;

#[derive(Clone, Debug)]
pub struct Adam {
    pub beta_1: f32,
    pub beta_2: f32,
    pub epsilon: f32,
}

impl Adam {
    /// β = (0.9, 0.999), burn's and torch's defaults.
    pub fn new(epsilon: f32) -> Self {
        Self {
            beta_1: 0.9,
            beta_2: 0.999,
            epsilon,
        }
    }

    pub fn init(self) -> ModuleOptimizer {
        ModuleOptimizer::from(self)
    }
}

impl Optimizer for Adam {
    type State<const D: usize> = AdamState<D>;

    fn step<const D: usize>(
        &self,
        lr: LearningRate,
        tensor: Tensor<D>,
        grad: Tensor<D>,
        state: Option<Self::State<D>>,
    ) -> (Tensor<D>, Option<Self::State<D>>) {
        let (device, shape) = (tensor.device(), tensor.shape());
        let mut p = to_vec(tensor);
        let g = to_vec(grad);
        let (time, mut m, mut v) = match state {
            Some(s) => (
                s.momentum.time + 1,
                to_vec(s.momentum.moment_1),
                to_vec(s.momentum.moment_2),
            ),
            None => (1, vec![0.0; g.len()], vec![0.0; g.len()]),
        };
        let (b1, b2) = (self.beta_1, self.beta_2);
        // The same f32 operations in the same order as burn's, so results match to the bit.
        let bias2_sqrt = (1.0 - b2.powi(time as i32)).sqrt();
        let factor = bias2_sqrt / (1.0 - b1.powi(time as i32));
        let eps = self.epsilon * bias2_sqrt;
        let lr = lr as f32;
        for (((p, m), v), g) in p.iter_mut().zip(&mut m).zip(&mut v).zip(&g) {
            *m = *m * b1 + *g * (1.0 - b1);
            *v = *v * b2 + *g * *g * (1.0 - b2);
            *p -= *m * factor / (v.sqrt() + eps) * lr;
        }
        let tensor = |x: Vec<f32>| Tensor::from_data(TensorData::new(x, shape.clone()), &device);
        let momentum = AdaptiveMomentumState::new(time, tensor(m), tensor(v));
        (tensor(p), Some(AdamState::new(momentum)))
    }

    fn to_device<const D: usize>(mut state: Self::State<D>, device: &Device) -> Self::State<D> {
        state.momentum = state.momentum.to_device(device);
        state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use burn::nn::{Linear, LinearConfig};
    use burn::optim::{AdamConfig, GradientsParams};

    fn train(mut layer: Linear, mut optim: ModuleOptimizer, steps: usize) -> Vec<f32> {
        let device = layer.weight.device();
        for i in 0..steps {
            let x = Tensor::<2>::from_floats(
                [
                    [1.0, -2.0, 0.5, 3.0, i as f32 * 0.1],
                    [0.2, 0.1, -1.0, 0.0, 2.0],
                ],
                &device,
            );
            let loss = layer.forward(x).powf_scalar(2.0).sum();
            let grads = GradientsParams::from_grads(loss.backward(), &layer);
            layer = optim.step(1e-2, layer, grads);
        }
        let mut out = to_vec(layer.weight.val());
        out.extend(to_vec(layer.bias.unwrap().val()));
        out
    }

    #[test]
    fn matches_burns_adam() {
        let layer: Linear = LinearConfig::new(5, 3).init(&Device::flex().autodiff());
        let eps = 1e-5;
        let ours = train(layer.clone(), Adam::new(eps).init(), 30);
        let burns = train(
            layer.clone(),
            AdamConfig::new().with_epsilon(eps).init(),
            30,
        );
        let start = train(layer, Adam::new(eps).init(), 0);
        assert_ne!(ours, start, "the parameters moved");
        for (a, b) in ours.iter().zip(&burns) {
            assert!((a - b).abs() <= 1e-6 * b.abs().max(1.0), "{a} vs {b}");
        }
    }
}
