//! Which parameters a loss moves, for the agent tests: a named auxiliary loss of an evaluation,
//! and whether a module has a non-zero gradient.

use burn::module::{Module, ModuleVisitor, Param};
use burn::optim::GradientsParams;
use burn::prelude::*;
use hwmrl_agents::tensor::to_vec;
use hwmrl_agents::Evaluation;

pub fn loss<'a>(eval: &'a Evaluation, name: &str) -> &'a Tensor<1> {
    &eval
        .aux_losses
        .iter()
        .find(|(n, _)| *n == name)
        .expect(name)
        .1
}

/// Σ|grad| over a module's parameters (0 when none has a gradient).
struct Moved<'a> {
    grads: &'a GradientsParams,
    total: f64,
}

impl ModuleVisitor for Moved<'_> {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        if let Some(g) = self.grads.get::<D>(param.id) {
            self.total += to_vec(g.abs().sum())[0] as f64;
        }
    }
}

pub fn moved<M: Module>(m: &M, grads: &GradientsParams) -> bool {
    let mut v = Moved { grads, total: 0.0 };
    m.visit(&mut v);
    v.total > 0.0
}
