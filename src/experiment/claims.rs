//! The paper's claims against our results: on a family's headline scenario, for each method
//! and metric the experiment file gives the paper's numbers for (and the reference's), the
//! paper orders the reference and the method one way (e.g. hwm's SR above ppo_e2e's); our
//! seeds order them the same way or not, significantly or not (Welch's p below [`ALPHA`]).
//! The report gives them as a table and a paragraph that counts them and cites the significant
//! ones, so that the comparison with the paper is generated from the results like the tables.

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

/// One of the paper's claims and, once both cells are measured, how our seeds order it.
struct Claim {
    text: String,
    paper: (f64, f64),
    ours: Option<Ours>,
}

struct Ours {
    means: (f64, f64),
    p: Option<f64>,
}

impl Claim {
    fn verdict(&self) -> Option<Verdict> {
        let o = self.ours.as_ref()?;
        Verdict::of(self.paper, o.means, o.p)
    }

    fn cells(&self) -> Vec<String> {
        let (p_ref, p_m) = self.paper;
        let mut line = vec![self.text.clone(), format!("{p_ref:.3} vs {p_m:.3}")];
        line.extend(match &self.ours {
            Some(o) => [
                format!("{:.3} vs {:.3}", o.means.0, o.means.1),
                o.p.map_or("–".into(), format_p),
                self.verdict()
                    .map_or("–", |v| v.text(o.p.is_some()))
                    .to_string(),
            ],
            None => ["–".into(), "–".into(), "not measured yet".into()],
        });
        line
    }

    /// "hwm's SR above neural_slam's (0.641 vs 0.758, p 0.017)".
    fn cited(&self) -> String {
        match &self.ours {
            Some(Ours {
                means, p: Some(p), ..
            }) => format!(
                "{} ({:.3} vs {:.3}, p {})",
                self.text,
                means.0,
                means.1,
                format_p(*p)
            ),
            _ => self.text.clone(),
        }
    }
}

/// The claims of one family: for each method and metric the file gives the paper's numbers
/// for (and the reference's), the order the paper gives them.
fn claims(spec: &ExperimentSpec, results: &Collected, family: &str) -> Vec<Claim> {
    let reference = spec.reference();
    let scenario = preset_name(&spec.eval.headline);
    let paper = |name: &str, metric: Metric| {
        let method = spec.methods.iter().find(|m| m.name == name)?;
        method.paper.get(family)?.get(metric).map(|n| n.mean)
    };
    let mut claims = Vec::new();
    for m in spec.methods.iter().filter(|m| m.name != reference) {
        for metric in Metric::ALL {
            let (Some(p_ref), Some(p_m)) = (paper(reference, metric), paper(&m.name, metric))
            else {
                continue;
            };
            let Some(word) = order_word(p_ref, p_m) else {
                continue;
            };
            let ours = results
                .entry(reference, reference, family, &scenario, metric)
                .zip(results.entry(&m.name, reference, family, &scenario, metric))
                .map(|(r, e)| Ours {
                    means: (r.summary.mean, e.summary.mean),
                    p: e.welch.map(|w| w.p_two_sided),
                });
            claims.push(Claim {
                text: format!("{reference}'s {} {word} {}'s", metric.label(), m.name),
                paper: (p_ref, p_m),
                ours,
            });
        }
    }
    claims
}

/// The claims of one family as a table under a heading, followed by a paragraph that sums
/// them up; empty where the file gives the paper's numbers for no pair of the reference and
/// another method.
pub fn table(spec: &ExperimentSpec, results: &Collected, family: &str) -> String {
    let claims = claims(spec, results, family);
    if claims.is_empty() {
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
        "### The paper's claims on {}\n\nHow the paper's means order `{}` and each method, and \
         whether the means over our seeds order them the same way (Welch's p below {ALPHA}: \
         significant).\n\n",
        preset_name(&spec.eval.headline),
        spec.reference(),
    );
    s += &row(&header.map(String::from));
    s += &row(&vec!["---".to_string(); header.len()]);
    s.extend(claims.iter().map(|c| row(&c.cells())));
    s.push('\n');
    s += &summary(&claims);
    s
}

/// The paragraph under the claims table: how many hold, keep the order, turn it round or are
/// contradicted, citing the significant ones with their means and p.
fn summary(claims: &[Claim]) -> String {
    let with =
        |v: Verdict| -> Vec<&Claim> { claims.iter().filter(|c| c.verdict() == Some(v)).collect() };
    let cite = |cs: &[&Claim]| cs.iter().map(|c| c.cited()).collect::<Vec<_>>().join("; ");
    let (holds, contradicted) = (with(Verdict::Holds), with(Verdict::Contradicted));
    let (same, opposite) = (
        with(Verdict::SameOrder).len(),
        with(Verdict::Opposite).len(),
    );
    let (equal, unmeasured) = (
        with(Verdict::Equal).len(),
        claims.iter().filter(|c| c.ours.is_none()).count(),
    );
    let lead = format!(
        "In our world, of the paper's {} here,",
        counted(claims.len(), "claim", "claims")
    );
    let mut parts = vec![match holds.len() {
        0 => format!("{lead} none holds significantly."),
        n => format!(
            "{lead} {} (p < {ALPHA}): {}.",
            counted(n, "holds", "hold"),
            cite(&holds)
        ),
    }];
    let keep = |n| counted(n, "keeps the paper's order", "keep the paper's order");
    let turn = |n| counted(n, "goes the other way", "go the other way");
    match (same, opposite) {
        (0, 0) => {}
        (n, 0) => parts.push(format!("{}, not significantly.", keep(n))),
        (0, n) => parts.push(format!("{}, not significantly.", turn(n))),
        (s, o) => parts.push(format!("{} and {}, none significantly.", keep(s), turn(o))),
    }
    if !contradicted.is_empty() {
        parts.push(format!(
            "{} (p < {ALPHA}): {}.",
            counted(contradicted.len(), "is contradicted", "are contradicted"),
            cite(&contradicted)
        ));
    }
    if equal > 0 {
        parts.push(format!("{} equal here.", counted(equal, "is", "are")));
    }
    if unmeasured > 0 {
        parts.push(format!(
            "{} not measured yet.",
            counted(unmeasured, "is", "are")
        ));
    }
    parts.join(" ") + "\n\n"
}

/// "1 holds", "3 hold".
fn counted(n: usize, one: &str, many: &str) -> String {
    format!("{n} {}", if n == 1 { one } else { many })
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

    fn claim(text: &str, paper: (f64, f64), means: (f64, f64), p: f64) -> Claim {
        Claim {
            text: text.into(),
            paper,
            ours: Some(Ours { means, p: Some(p) }),
        }
    }

    #[test]
    fn the_summary_counts_every_verdict_and_cites_the_significant_ones() {
        // Verdicts follow from the paper's order, ours and p: the paper puts a above b and c
        // in SR and SPL, and a's CR below c's.
        let (up, cr) = ((0.75, 0.63), (0.20, 0.31));
        let claims = [
            claim("a's SR above b's", up, (0.7, 0.6), 0.01), // holds
            claim("a's SPL above b's", up, (0.7, 0.6), 0.2), // same order
            claim("a's SR above c's", up, (0.5, 0.6), 0.3),  // other way
            claim("a's SPL above c's", up, (0.5, 0.6), 0.4), // other way
            claim("a's CR below c's", cr, (0.3, 0.1), 0.0004), // contradicted
            Claim {
                text: "a's SR above d's".into(),
                paper: (0.75, 0.7),
                ours: None,
            },
        ];
        assert_eq!(
            summary(&claims),
            "In our world, of the paper's 6 claims here, 1 holds (p < 0.05): a's SR above \
             b's (0.700 vs 0.600, p 0.010). 1 keeps the paper's order and 2 go the other way, \
             none significantly. 1 is contradicted (p < 0.05): a's CR below c's (0.300 vs \
             0.100, p < 0.001). 1 is not measured yet.\n\n"
        );
        assert_eq!(
            summary(&claims[2..4]),
            "In our world, of the paper's 2 claims here, none holds significantly. 2 go the \
             other way, not significantly.\n\n"
        );
    }
}
