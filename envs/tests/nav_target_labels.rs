//! The per-observation labels through the public API: `reach` and the target labels describe
//! the observation the step was taken from, and `target_risk` ahead is the future the env then
//! produces when the robot walks ahead.

use hwmrl_envs::nav::{labels, LocalMapConfig, NavConfig, NavEnv, ObstacleConfig, ObstaclePreset};
use hwmrl_envs::{Action, Env, InfoRead, ObsBatch};
use rand::{Rng, SeedableRng};

fn cfg(preset: ObstaclePreset) -> NavConfig {
    NavConfig {
        resolution: 16,
        obstacles: ObstacleConfig::preset(preset),
        target_rings: vec![0.5, 2.0],
        ..Default::default()
    }
}

fn field(env: &NavEnv, info: &ObsBatch, name: &str) -> Vec<f32> {
    let i = env.info_space().index_of(name).expect(name);
    info.fields[i].to_f32()
}

#[test]
fn reach_and_target_reach_label_the_observation_acted_from() {
    let c = cfg(ObstaclePreset::Static);
    let mut env = NavEnv::new(&c).unwrap();
    let mut obs = ObsBatch::zeros(env.observation_space(), 1);
    let mut info = ObsBatch::zeros(env.info_space(), 1);
    env.reset(Some(5), &mut obs.row_mut(0)).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2);
    for _ in 0..40 {
        let ep = env.episode().unwrap();
        let grid = &env.world().unwrap().grid;
        let mut want = vec![0.0; 8 * 3];
        for (k, d) in [c.reach_distance, 0.5, 2.0].into_iter().enumerate() {
            let budget = d + c.reach_budget() - c.reach_distance;
            let out = &mut want[8 * k..8 * (k + 1)];
            labels::reach(grid, ep.pos, ep.heading, d, budget, false, out);
        }
        env.step(
            Action::Discrete(rng.random_range(1..4)),
            &mut obs.row_mut(0),
            &mut info.row_mut(0),
        );
        let mut got = field(&env, &info, "reach");
        got.extend(field(&env, &info, "target_reach"));
        assert_eq!(got, want);
        assert!(field(&env, &info, "target_risk").iter().all(|&r| r == 0.0));
    }
}

/// Walking ahead for K steps from random states of dense episodes: every step that eq. 4 calls
/// dangerous (a contact, or a pedestrian within τ_d after the step) was foreseen by the label of
/// the 2 m target ahead, and few foreseen walks stayed clear (the label also counts a
/// pedestrian passing within τ_d during a step).
#[test]
fn target_risk_ahead_foresees_the_walk_ahead() {
    let c = cfg(ObstaclePreset::Dense);
    let ahead = 8; // ring 2.0 m, direction 0
    let (mut foreseen, mut happened, mut both, mut trials) = (0, 0, 0, 0);
    for trial in 0..300u64 {
        let mut env = NavEnv::new(&c).unwrap();
        let mut obs = ObsBatch::zeros(env.observation_space(), 1);
        let mut info = ObsBatch::zeros(env.info_space(), 1);
        env.reset(Some(trial), &mut obs.row_mut(0)).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(trial);
        for _ in 0..rng.random_range(0..30) {
            env.step(
                Action::Discrete(rng.random_range(1..4)),
                &mut obs.row_mut(0),
                &mut info.row_mut(0),
            );
        }
        let (mut label, mut danger, mut slid) = (None, false, false);
        for _ in 0..c.risk_k {
            env.step(
                Action::Discrete(1),
                &mut obs.row_mut(0),
                &mut info.row_mut(0),
            );
            label.get_or_insert(field(&env, &info, "target_risk")[ahead] > 0.5);
            danger |= field(&env, &info, "contact_moving")[0] > 0.5
                || field(&env, &info, "d_obs")[0] < c.risk_tau_d;
            slid |= field(&env, &info, "contact_static")[0] > 0.5;
        }
        if slid {
            continue;
        }
        let label = label.unwrap();
        trials += 1;
        foreseen += usize::from(label);
        happened += usize::from(danger);
        both += usize::from(label && danger);
        assert!(label || !danger, "trial {trial}: a danger the label missed");
    }
    assert!(
        trials >= 60 && happened >= 10,
        "{trials} walks, {happened} dangerous"
    );
    eprintln!("{trials} walks: {happened} dangerous, {foreseen} foreseen, {both} both");
    assert!(
        both * 10 >= foreseen * 8,
        "{both} of {foreseen} foreseen walks were dangerous"
    );
}

/// A consumer that reads fewer info fields (`Env::select_info`) gets the same dense episode:
/// the same observations, rewards and read fields, and zeros in the searched labels it does
/// not read, where the full env's are not all zero.
#[test]
fn unread_labels_are_zero_and_change_nothing_else() {
    let c = NavConfig {
        local_map: LocalMapConfig {
            cells: 8,
            ..Default::default()
        },
        ..cfg(ObstaclePreset::Dense)
    };
    let searched = ["reach", "target_reach", "target_risk", "local_map"];
    for read in [
        vec![],
        vec!["reach"],
        vec!["target_reach", "target_risk"],
        vec!["local_map", "d_obs"],
    ] {
        let (mut a, mut b) = (NavEnv::new(&c).unwrap(), NavEnv::new(&c).unwrap());
        b.select_info(&InfoRead::Only(read.clone()));
        let mut obs = [a.observation_space(), b.observation_space()].map(|s| ObsBatch::zeros(s, 1));
        let mut info = [a.info_space(), b.info_space()].map(|s| ObsBatch::zeros(s, 1));
        a.reset(Some(9), &mut obs[0].row_mut(0)).unwrap();
        b.reset(Some(9), &mut obs[1].row_mut(0)).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let mut unread_sum = 0.0;
        for _ in 0..60 {
            let action = Action::Discrete(rng.random_range(1..4));
            let [o0, o1] = &mut obs;
            let [i0, i1] = &mut info;
            let (s0, s1) = (
                a.step(action, &mut o0.row_mut(0), &mut i0.row_mut(0)),
                b.step(action, &mut o1.row_mut(0), &mut i1.row_mut(0)),
            );
            assert_eq!((s0.reward, s0.done()), (s1.reward, s1.done()));
            if s0.done() {
                break;
            }
            for f in 0..o0.fields.len() {
                assert_eq!(o0.fields[f].to_f32(), o1.fields[f].to_f32());
            }
            for spec in &a.info_space().fields {
                let name = spec.name.as_str();
                let (full, fewer) = (field(&a, i0, name), field(&b, i1, name));
                if read.contains(&name) || !searched.contains(&name) {
                    assert_eq!(full, fewer, "{name} with {read:?}");
                } else {
                    unread_sum += full.iter().sum::<f32>();
                    assert!(fewer.iter().all(|&v| v == 0.0), "{name} with {read:?}");
                }
            }
        }
        assert!(
            unread_sum > 0.0,
            "the full env's unread labels are all zero ({read:?})"
        );
    }
}
