//! tanh and sigmoid that are fast on the CPU.
//!
//! The flex backend evaluates `tanh` with scalar libm calls, which made up 60% of a CartPole
//! PPO run. Here the value is computed by a vectorisable rational approximation (Eigen's
//! `generic_fast_tanh_float`, max error a few ulp) over the raw buffer, and the gradient is
//! attached as (1 − y²) through `y + (x − stop_grad(x))·(1 − y²)`, which equals y in value and
//! has tanh's derivative.

use burn::prelude::*;

const CLAMP: f32 = 7.905_311;
const ALPHA: [f32; 7] = [
    4.893_524_6e-3,
    6.372_619_3e-4,
    1.485_722_4e-5,
    5.122_297e-8,
    -8.604_671_5e-11,
    2.000_187_9e-13,
    -2.760_768_5e-16,
];
const BETA: [f32; 4] = [4.893_525e-3, 2.268_434_7e-3, 1.185_347_1e-4, 1.198_258_4e-6];

/// tanh of one value; branch-free (max/min, not `clamp`, which checks NaN order) so that a
/// loop over a slice vectorises.
#[inline(always)]
pub fn tanh_scalar(x: f32) -> f32 {
    let x = x.max(-CLAMP).min(CLAMP);
    let x2 = x * x;
    let p = (((((ALPHA[6] * x2 + ALPHA[5]) * x2 + ALPHA[4]) * x2 + ALPHA[3]) * x2 + ALPHA[2]) * x2
        + ALPHA[1])
        * x2
        + ALPHA[0];
    let q = ((BETA[3] * x2 + BETA[2]) * x2 + BETA[1]) * x2 + BETA[0];
    x * p / q
}

fn map_values<const D: usize>(x: &Tensor<D>, f: impl Fn(f32) -> f32) -> Tensor<D> {
    let data = x.clone().detach().into_data().convert::<f32>();
    let shape = data.shape().clone();
    let mut values: Vec<f32> = data.try_into_vec::<f32>().expect("f32 data");
    values.iter_mut().for_each(|v| *v = f(*v));
    Tensor::from_data(TensorData::new(values, shape), &x.device())
}

/// Attach the derivative `dy` (a constant) to the value `y` computed outside autodiff.
fn with_gradient<const D: usize>(x: Tensor<D>, y: Tensor<D>, dy: Tensor<D>) -> Tensor<D> {
    if !x.is_autodiff() {
        return y;
    }
    y + (x.clone() - x.detach()) * dy
}

pub fn tanh<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let y = map_values(&x, tanh_scalar);
    let dy = y.clone().powi_scalar(2).neg() + 1.0;
    with_gradient(x, y, dy)
}

/// σ(x) = (1 + tanh(x/2)) / 2.
pub fn sigmoid<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    let y = map_values(&x, |v| 0.5 * tanh_scalar(0.5 * v) + 0.5);
    let dy = y.clone() * (y.clone().neg() + 1.0);
    with_gradient(x, y, dy)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_libm_tanh() {
        for i in -2000..=2000 {
            let x = i as f32 * 0.01;
            assert!((tanh_scalar(x) - x.tanh()).abs() < 5e-7, "x = {x}");
        }
    }

    #[test]
    fn value_and_gradient_match_burns_own_ops() {
        let device = Device::flex().autodiff();
        let data = [[-3.0f32, -0.5, 0.0, 0.7, 4.0]];
        for (ours, theirs) in [
            (
                tanh as fn(Tensor<2>) -> Tensor<2>,
                burn::tensor::activation::tanh as fn(Tensor<2>) -> Tensor<2>,
            ),
            (sigmoid, burn::tensor::activation::sigmoid),
        ] {
            let x1 = Tensor::<2>::from_floats(data, &device).require_grad();
            let x2 = Tensor::<2>::from_floats(data, &device).require_grad();
            let (y1, y2) = (ours(x1.clone()), theirs(x2.clone()));
            y1.clone()
                .to_data()
                .assert_approx_eq::<f32>(&y2.to_data(), burn::tensor::Tolerance::absolute(1e-6));
            let (g1, g2) = (
                (y1 * 3.0).sum().backward(),
                (theirs(x2.clone()) * 3.0).sum().backward(),
            );
            x1.grad(&g1).unwrap().to_data().assert_approx_eq::<f32>(
                &x2.grad(&g2).unwrap().to_data(),
                burn::tensor::Tolerance::absolute(1e-5),
            );
        }
    }
}
