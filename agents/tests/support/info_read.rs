//! Checks that an agent reads no info field beyond those it declares (`Agent::info_read`):
//! zeroing the others, as an env that skips their labels does, changes neither its actions
//! nor its losses.

use hwmrl_agents::tensor::to_vec;
use hwmrl_agents::{ActMode, Agent, Evaluation, Phase, Spaces};
use hwmrl_envs::InfoRead;

use super::synthetic::{rollout_reading, step, zero_unread};

fn numbers(e: &Evaluation) -> Vec<Vec<f32>> {
    let heads = e
        .heads
        .iter()
        .flat_map(|h| [h.log_prob.clone(), h.entropy.clone(), h.value.clone()].map(to_vec));
    let aux = e.aux_losses.iter().map(|(_, l)| to_vec(l.clone()));
    heads.chain(aux).collect()
}

/// The same synthetic rollout with all info or only the declared fields: the same actions and
/// the same evaluation.
pub fn training_reads_only_what_it_declares<A: Agent>(agent: &A, spaces: &Spaces) {
    let read = agent.info_read(Phase::Training);
    let full = rollout_reading(agent, spaces, 12, 2, 5, &InfoRead::All);
    let fewer = rollout_reading(agent, spaces, 12, 2, 5, &read);
    assert_eq!(full.1, fewer.1, "act, with {read:?}");
    assert_eq!(
        numbers(&agent.evaluate(&full.0)),
        numbers(&agent.evaluate(&fewer.0)),
        "evaluate, with {read:?}"
    );
}

/// Greedy acting with `observe` after every step, as evaluation does: the same actions.
pub fn acting_reads_only_what_it_declares<A: Agent>(agent: &A, spaces: &Spaces) {
    let envs = 2;
    let read = agent.info_read(Phase::Acting);
    let play = |read: &InfoRead| {
        let mut memory = agent.new_memory(envs);
        (0..20)
            .map(|t| {
                let (obs, mut info) = step(spaces, envs, t);
                zero_unread(&mut info, &spaces.info, read);
                let starts = vec![t % 7 == 0; envs];
                let act = agent.act(&obs, &starts, &mut memory, ActMode::Greedy);
                agent.observe(&info, &mut memory);
                act.heads
                    .iter()
                    .map(|h| h.log_prob.clone())
                    .collect::<Vec<_>>()
            })
            .collect::<Vec<_>>()
    };
    assert_eq!(play(&InfoRead::All), play(&read), "with {read:?}");
}
