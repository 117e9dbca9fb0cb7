//! The paper's claims against our results: on a family's headline scenario, for each method
//! and metric the experiment file gives the paper's numbers for (and the reference's), the
//! paper orders the reference and the method one way (e.g. hwm's SR above ppo_e2e's); our
//! seeds order them the same way or not, significantly or not (Welch's p below [`ALPHA`]).

use super::report::{format_p, preset_name, row};
use super::spec::{ExperimentSpec, Metric};
use super::table::Collected;

/// Below this Welch p a difference counts as significant.
pub const ALPHA: f64 = 0.05;

/// How our means order against the paper's.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Verdict {
    /// The same order, p < ALPHA.
    Holds,
    /// The same order, p ≥ ALPHA or untestable.
    SameOrder,
    /// The opposite order, p ≥ ALPHA or untestable.
    Opposite,
    /// The opposite order, p < ALPHA.
    Contradicted,
    /// Equal means.
    Equal,
}

impl Verdict {
    /// `None` where the paper's numbers are equal (it claims no order).
    pub fn of(paper: (f64, f64), ours: (f64, f64), p: Option<f64>) -> Option<Verdict> {
        let order = |(reference, method): (f64, f64)| reference.total_cmp(&method);
        let claimed = order(paper);
        if claimed.is_eq() {
            return None;
        }
        let significant = p.is_some_and(|p| p < ALPHA);
        Some(match (order(ours), significant) {
            (o, _) if o.is_eq() => Verdict::Equal,
            (o, true) if o == claimed => Verdict::Holds,
            (o, false) if o == claimed => Verdict::SameOrder,
            (_, true) => Verdict::Contradicted,
            (_, false) => Verdict::Opposite,
        })
    }

    /// `tested`: whether there was a p (fewer than two seeds, or no spread, leave none).
    pub fn text(self, tested: bool) -> &'static str {
        match (self, tested) {
            (Verdict::Holds, _) => "holds (p < 0.05)",
            (Verdict::SameOrder, true) => "same order, not significant",
            (Verdict::SameOrder, false) => "same order, untested",
            (Verdict::Opposite, true) => "opposite order, not significant",
            (Verdict::Opposite, false) => "opposite order, untested",
            (Verdict::Contradicted, _) => "contradicted (p < 0.05)",
            (Verdict::Equal, _) => "equal here",
        }
    }
}

/// The claims of one family as a table under a heading; empty where the file gives the paper's
/// numbers for no pair of the reference and another method.
pub fn table(spec: &ExperimentSpec, results: &Collected, family: &str) -> String {
    let reference = spec.reference();
    let scenario = preset_name(&spec.eval.headline);
    let paper = |name: &str, metric: Metric| {
        let method = spec.methods.iter().find(|m| m.name == name)?;
        method.paper.get(family)?.get(metric).map(|n| n.mean)
    };
    let mut rows = Vec::new();
    for m in spec.methods.iter().filter(|m| m.name != reference) {
        for metric in Metric::ALL {
            let (Some(p_ref), Some(p_m)) = (paper(reference, metric), paper(&m.name, metric))
            else {
                continue;
            };
            let Some(word) = order_word(p_ref, p_m) else {
                continue;
            };
            let claim = format!("{reference}'s {} {word} {}'s", metric.label(), m.name);
            let ours = results
                .entry(reference, reference, family, &scenario, metric)
                .zip(results.entry(&m.name, reference, family, &scenario, metric));
            let cells = match ours {
                Some((r, e)) => {
                    let p = e.welch.map(|w| w.p_two_sided);
                    let verdict = Verdict::of((p_ref, p_m), (r.summary.mean, e.summary.mean), p);
                    [
                        format!("{:.3} vs {:.3}", r.summary.mean, e.summary.mean),
                        p.map_or("–".into(), format_p),
                        verdict.map_or("–", |v| v.text(p.is_some())).to_string(),
                    ]
                }
                None => ["–".into(), "–".into(), "not measured yet".into()],
            };
            let mut line = vec![claim, format!("{p_ref:.3} vs {p_m:.3}")];
            line.extend(cells);
            rows.push(row(&line));
        }
    }
    if rows.is_empty() {
        return String::new();
    }
    let header = [
        "claim",
        "paper",
        "ours (means over seeds)",
        "Welch p",
        "in our world",
    ];
    let mut s = format!(
        "### The paper's claims on {scenario}\n\nHow the paper's means order `{reference}` and \
         each method, and whether the means over our seeds order them the same way (Welch's p \
         below {ALPHA}: significant).\n\n"
    );
    s += &row(&header.map(String::from));
    s += &row(&vec!["---".to_string(); header.len()]);
    s.extend(rows);
    s.push('\n');
    s
}

/// "above" or "below": how the paper's numbers place the reference against the method.
fn order_word(reference: f64, method: f64) -> Option<&'static str> {
    match reference.total_cmp(&method) {
        std::cmp::Ordering::Greater => Some("above"),
        std::cmp::Ordering::Less => Some("below"),
        std::cmp::Ordering::Equal => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn verdicts_follow_the_order_and_the_significance() {
        // The paper: reference 0.75 above the method's 0.63; a lower-is-better metric is
        // ordered the same way (the paper's CR 0.20 below 0.31).
        let paper = (0.75, 0.63);
        let cases = [
            (paper, (0.7, 0.6), Some(0.01), Some(Verdict::Holds)),
            (paper, (0.7, 0.6), Some(0.2), Some(Verdict::SameOrder)),
            (paper, (0.7, 0.6), None, Some(Verdict::SameOrder)),
            (paper, (0.5, 0.6), Some(0.3), Some(Verdict::Opposite)),
            (paper, (0.5, 0.6), Some(0.04), Some(Verdict::Contradicted)),
            (paper, (0.6, 0.6), Some(1.0), Some(Verdict::Equal)),
            ((0.20, 0.31), (0.5, 0.65), Some(0.02), Some(Verdict::Holds)),
            ((0.4, 0.4), (0.5, 0.6), Some(0.01), None),
        ];
        for (paper, ours, p, want) in cases {
            assert_eq!(
                Verdict::of(paper, ours, p),
                want,
                "{paper:?} {ours:?} {p:?}"
            );
        }
        // Without a p (one seed) an order is reported as untested, not as "not significant".
        let one_seed = Verdict::of(paper, (0.7, 0.6), None).unwrap();
        assert_eq!(one_seed.text(false), "same order, untested");
        assert_eq!(one_seed.text(true), "same order, not significant");
    }
}
