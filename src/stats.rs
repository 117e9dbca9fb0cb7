//! The statistics a paper reports over episodes or seeds: mean, sample standard deviation,
//! 95% confidence half-width (Student's t) and Welch's two-sample t-test, as scipy computes them.

use serde::Serialize;
use statrs::distribution::{ContinuousCDF, StudentsT};

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    pub n: usize,
    pub mean: f64,
    /// Sample standard deviation (ddof = 1); 0 for a single value.
    pub sd: f64,
    /// Half-width of the 95% confidence interval of the mean: t(0.975, n−1)·sd/√n.
    pub ci95: f64,
}

pub fn summarize(xs: &[f64]) -> Summary {
    let n = xs.len();
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return Summary {
            n,
            mean,
            sd: 0.0,
            ci95: f64::NAN,
        };
    }
    let sd = (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    let t = StudentsT::new(0.0, 1.0, (n - 1) as f64)
        .expect("n >= 2")
        .inverse_cdf(0.975);
    Summary {
        n,
        mean,
        sd,
        ci95: t * sd / (n as f64).sqrt(),
    }
}

/// Population standard deviation (ddof = 0), as `std_return` in SB3's `evaluate_policy`.
pub fn std_population(xs: &[f64]) -> f64 {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    (xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt()
}

#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Welch {
    pub t: f64,
    pub dof: f64,
    pub p_two_sided: f64,
}

/// Welch's t-test of equal means without assuming equal variances
/// (`scipy.stats.ttest_ind(a, b, equal_var=False)`).
pub fn welch_t_test(a: &[f64], b: &[f64]) -> Welch {
    let (sa, sb) = (summarize(a), summarize(b));
    let (va, vb) = (sa.sd.powi(2) / sa.n as f64, sb.sd.powi(2) / sb.n as f64);
    let t = (sa.mean - sb.mean) / (va + vb).sqrt();
    let dof = (va + vb).powi(2) / (va.powi(2) / (sa.n - 1) as f64 + vb.powi(2) / (sb.n - 1) as f64);
    let dist = StudentsT::new(0.0, 1.0, dof).expect("positive dof");
    Welch {
        t,
        dof,
        p_two_sided: 2.0 * dist.cdf(-t.abs()),
    }
}
