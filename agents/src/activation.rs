//! tanh and sigmoid that are fast on the CPU.
//!
//! The flex backend evaluates `tanh` with scalar libm calls, which made up 60% of a CartPole
//! PPO run. Here vectorised passes over the raw buffer compute the value y (a rational
//! approximation: Eigen's `generic_fast_tanh_float`, max error a few ulp), the derivative y'
//! from y, and c = y − x·y'; the output is `x·y' + c`, which equals y in value and has y' as
//! its gradient, at the cost of two autodiff ops.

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

/// tanh' from the value y = tanh(x).
#[inline(always)]
fn tanh_slope(y: f32) -> f32 {
    1.0 - y * y
}

/// σ(x) = (1 + tanh(x/2)) / 2.
#[inline(always)]
fn sigmoid_scalar(x: f32) -> f32 {
    0.5 * tanh_scalar(0.5 * x) + 0.5
}

/// σ' = σ(1 − σ), from the value.
#[inline(always)]
fn sigmoid_slope(y: f32) -> f32 {
    y * (1.0 - y)
}

/// `x.iter().map(f).collect()`, without zeroing the buffer first, and inlined so that it
/// compiles with the caller's target features (`collect` is not, and stays SSE2).
#[inline(always)]
fn map_collect(x: &[f32], f: impl Fn(f32) -> f32) -> Vec<f32> {
    let mut out = Vec::with_capacity(x.len());
    for (o, &x) in out.spare_capacity_mut().iter_mut().zip(x) {
        o.write(f(x));
    }
    // SAFETY: the capacity is at least x.len(), and the loop wrote the first x.len() elements.
    unsafe { out.set_len(x.len()) };
    out
}

/// y = f(x) and, with `grad`, y' = slope(y) with y replaced by c = y − x·y'.
#[inline(always)]
fn eval(
    f: impl Fn(f32) -> f32,
    slope: impl Fn(f32) -> f32,
    x: &[f32],
    grad: bool,
) -> (Vec<f32>, Vec<f32>) {
    let mut y = map_collect(x, f);
    if !grad {
        return (y, Vec::new());
    }
    let dy = map_collect(&y, slope);
    for ((y, &x), &d) in y.iter_mut().zip(x).zip(&dy) {
        *y -= x * d;
    }
    (y, dy)
}

/// [`eval`], compiled for AVX2 (twice SSE2's width) where the CPU has it; the operations are
/// the same, so are the results.
fn eval_fast(
    f: impl Fn(f32) -> f32,
    slope: impl Fn(f32) -> f32,
    x: &[f32],
    grad: bool,
) -> (Vec<f32>, Vec<f32>) {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") {
        #[target_feature(enable = "avx2")]
        fn eval_avx2(
            f: impl Fn(f32) -> f32,
            slope: impl Fn(f32) -> f32,
            x: &[f32],
            grad: bool,
        ) -> (Vec<f32>, Vec<f32>) {
            eval(f, slope, x, grad)
        }
        // SAFETY: the CPU supports AVX2, checked just above.
        return unsafe { eval_avx2(f, slope, x, grad) };
    }
    eval(f, slope, x, grad)
}

fn apply<const D: usize>(
    x: Tensor<D>,
    f: impl Fn(f32) -> f32,
    slope: impl Fn(f32) -> f32,
) -> Tensor<D> {
    let grad = x.is_autodiff();
    let data = x.clone().detach().into_data().convert::<f32>();
    let shape = data.shape().clone();
    let xs = data.as_slice::<f32>().expect("f32 data");
    let (y, dy) = eval_fast(f, slope, xs, grad);
    let device = x.device();
    let tensor = |v: Vec<f32>| Tensor::from_data(TensorData::new(v, shape.clone()), &device);
    if grad {
        x * tensor(dy) + tensor(y)
    } else {
        tensor(y)
    }
}

pub fn tanh<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    apply(x, tanh_scalar, tanh_slope)
}

pub fn sigmoid<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    apply(x, sigmoid_scalar, sigmoid_slope)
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
