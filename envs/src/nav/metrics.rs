//! Episode metrics: success, SPL (habitat-lab), collision, contacts, PSC, geodesic, path length,
//! and how a failed episode ended (a STOP away from the goal, or the time limit).

use crate::Metric;

/// Running statistics of one episode.
#[derive(Clone, Debug, Default)]
pub struct EpisodeStats {
    pub steps: usize,
    pub success: bool,
    /// STOP ended the episode (else the time limit did, or it is still running).
    pub stopped: bool,
    pub moving_contacts: usize,
    pub static_contacts: usize,
    /// Steps with no moving obstacle within the personal-space radius.
    pub psc_steps: usize,
    pub geodesic: f32,
    pub path_length: f32,
}

/// SPL = S · l / max(l, p) with l the shortest-path length and p the length travelled.
pub fn spl(success: bool, shortest: f32, travelled: f32) -> f32 {
    if !success {
        return 0.0;
    }
    if shortest <= 0.0 {
        return 1.0;
    }
    shortest / shortest.max(travelled)
}

impl EpisodeStats {
    pub fn record(
        &mut self,
        moved: f32,
        contact_moving: bool,
        contact_static: bool,
        d_obs: f32,
        psc_radius: f32,
    ) {
        self.steps += 1;
        self.path_length += moved;
        self.moving_contacts += contact_moving as usize;
        self.static_contacts += contact_static as usize;
        self.psc_steps += (d_obs >= psc_radius) as usize;
    }

    pub fn metrics(&self) -> Vec<Metric> {
        let psc = if self.steps == 0 {
            1.0
        } else {
            self.psc_steps as f64 / self.steps as f64
        };
        vec![
            ("success", self.success as u8 as f64),
            (
                "spl",
                spl(self.success, self.geodesic, self.path_length) as f64,
            ),
            ("collision", (self.moving_contacts > 0) as u8 as f64),
            ("contacts", self.moving_contacts as f64),
            ("static_contacts", self.static_contacts as f64),
            ("psc", psc),
            ("geodesic", self.geodesic as f64),
            ("path_length", self.path_length as f64),
            ("failed_stop", (self.stopped && !self.success) as u8 as f64),
            ("timeout", !self.stopped as u8 as f64),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spl_matches_hand_computed_cases() {
        assert_eq!(spl(true, 4.0, 5.0), 0.8);
        assert_eq!(spl(true, 4.0, 3.5), 1.0);
        assert_eq!(spl(false, 4.0, 4.0), 0.0);
        let mut s = EpisodeStats {
            geodesic: 3.0,
            success: true,
            ..Default::default()
        };
        for _ in 0..16 {
            s.record(0.25, false, false, 9.0, 0.5);
        }
        s.record(0.0, true, false, 0.1, 0.5);
        let m = s.metrics();
        let get = |k: &str| m.iter().find(|(n, _)| *n == k).unwrap().1;
        assert_eq!(get("spl"), 0.75);
        assert_eq!(get("collision"), 1.0);
        assert_eq!(get("contacts"), 1.0);
        assert!((get("psc") - 16.0 / 17.0).abs() < 1e-12);
        // How it ended: the time limit (not stopped), a STOP at the goal, a STOP away from it.
        let ending = |s: &EpisodeStats| {
            let m = s.metrics();
            let get = |k: &str| m.iter().find(|(n, _)| *n == k).unwrap().1;
            (get("failed_stop"), get("timeout"))
        };
        assert_eq!(ending(&s), (0.0, 1.0));
        s.stopped = true;
        assert_eq!(ending(&s), (0.0, 0.0));
        s.success = false;
        assert_eq!(ending(&s), (1.0, 0.0));
    }
}
