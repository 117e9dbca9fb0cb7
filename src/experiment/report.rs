//! `experiment report`: `OUT/EXPERIMENT.md` and its figures in `OUT/EXPERIMENT/`, from the
//! result folders alone (no training, no evaluation). The text depends on nothing but the
//! experiment file, the configs it names and the results — no paths, dates or machine names —
//! so it regenerates byte for byte. Results of another config or protocol than their cells'
//! today are listed as stale; so are those of another world version, which no table counts.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use super::cell::Cell;
use super::claims;
use super::figures::{self, Figure};
use super::spec::{ExperimentSpec, LoadedSpec, Method, Metric};
use super::table::{Collected, Entry, Measure};
use crate::checkpoint::write_atomic;
use crate::config::to_yaml;

/// What the report wrote.
pub struct Written {
    pub report: PathBuf,
    pub figures: Vec<PathBuf>,
}

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error(transparent)]
    Results(#[from] super::results::ResultsError),
    #[error("{0}")]
    Io(String),
    #[error("drawing a figure: {0}")]
    Figure(String),
}

/// Write the report of `spec`'s `cells` from `results` into `out`.
pub fn write(
    spec: &LoadedSpec,
    cells: &[Cell],
    results: &Path,
    out: &Path,
) -> Result<Written, ReportError> {
    let collected = Collected::read(spec.spec(), results, &spec.name)?;
    let stale = stale(spec.spec(), cells, results);
    let fig_dir = out.join(&spec.name);
    std::fs::create_dir_all(&fig_dir).map_err(|e| io(&fig_dir, e))?;
    let figs = figures::all(spec.spec(), &collected).map_err(ReportError::Figure)?;
    let mut paths = Vec::new();
    for fig in &figs {
        let path = fig_dir.join(&fig.file);
        write_atomic(&path, fig.svg.as_bytes()).map_err(|e| io(&path, e))?;
        paths.push(path);
    }
    let text = markdown(&spec.name, spec.spec(), &collected, &figs, &stale);
    let report = out.join(format!("{}.md", spec.name));
    write_atomic(&report, text.as_bytes()).map_err(|e| io(&report, e))?;
    Ok(Written {
        report,
        figures: paths,
    })
}

fn io(path: &Path, e: std::io::Error) -> ReportError {
    ReportError::Io(format!("{}: {e}", path.display()))
}

/// `` `METHOD/FAMILY/seed-S`: why `` for each result that is not of its cell's config and
/// protocol today.
fn stale(spec: &ExperimentSpec, cells: &[Cell], results: &Path) -> Vec<String> {
    cells
        .iter()
        .filter_map(|c| {
            let why = c.stale_result(results, &spec.eval)?;
            Some(format!("`{}`: {why}", c.id()))
        })
        .collect()
}

/// The whole Markdown text.
pub fn markdown(
    name: &str,
    spec: &ExperimentSpec,
    results: &Collected,
    figs: &[Figure],
    stale: &[String],
) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Experiment `{name}`\n");
    md += &protocol(name, spec);
    for family in spec.families.keys() {
        let _ = writeln!(md, "## {family}\n");
        for scenario in &ordered_scenarios(spec) {
            md += &scenario_table(spec, results, family, scenario);
        }
        md += &claims::table(spec, results, family);
    }
    md += "## Figures\n\n";
    for fig in figs {
        let _ = writeln!(md, "![{}]({name}/{})\n", fig.title, fig.file);
    }
    md += &cells_table(spec, results);
    if !stale.is_empty() {
        md += "\n**Stale results**, of another config or protocol than the experiment file \
               gives their cells today (their method changed after they ran), or of another \
               world version. Those of this world are counted above until `hwmrl experiment \
               run` replaces them; those of another world are not counted:\n\n";
        for line in stale {
            let _ = writeln!(md, "- {line}");
        }
    }
    md
}

/// Scenario names, the headline first.
fn ordered_scenarios(spec: &ExperimentSpec) -> Vec<String> {
    let headline = preset_name(&spec.eval.headline);
    let mut names = vec![headline.clone()];
    names.extend(
        spec.eval
            .scenarios
            .iter()
            .map(preset_name)
            .filter(|n| n != &headline),
    );
    names
}

pub fn preset_name<T: serde::Serialize>(p: &T) -> String {
    to_yaml(p).trim_end().to_string()
}

/// `, METHOD's runs` and `, evaluated with `KEY: VALUE`, …` for a method that evaluates
/// another's runs and one with evaluation-only overrides.
fn evaluated_with(m: &Method) -> String {
    let mut s = m
        .runs_from
        .as_ref()
        .map_or(String::new(), |from| format!(", `{from}`'s runs"));
    let sets: Vec<String> = m
        .eval_set
        .iter()
        .map(|(k, v)| format!("`{}: {}`", k.as_str().unwrap_or_default(), preset_name(v)))
        .collect();
    if !sets.is_empty() {
        s += &format!(", evaluated with {}", sets.join(", "));
    }
    s
}

fn protocol(name: &str, spec: &ExperimentSpec) -> String {
    let e = &spec.eval;
    let methods: Vec<String> = spec
        .methods
        .iter()
        .map(|m| {
            format!(
                "`{}` (`{}`{})",
                m.name,
                m.config.display(),
                evaluated_with(m)
            )
        })
        .collect();
    let seeds: Vec<String> = spec.seeds.iter().map(u64::to_string).collect();
    let counts: Vec<String> = e.sweep.counts.iter().map(usize::to_string).collect();
    let mut s = format!(
        "Generated by `hwmrl experiment report` from the result folders of `{name}` alone \
         (`results/{name}/METHOD/FAMILY/seed-S/`).\n\n"
    );
    let _ = writeln!(s, "- Methods: {}.", methods.join(", "));
    let _ = writeln!(s, "- Seeds: {}.", seeds.join(", "));
    let _ = writeln!(
        s,
        "- Evaluation: `{}` split, {} episodes per scenario and seed, {} actions, env seed {} \
         (the same episodes for every method).",
        preset_name(&e.split),
        e.episodes,
        preset_name(&e.policy),
        e.seed
    );
    if !counts.is_empty() {
        let _ = writeln!(
            s,
            "- Density sweep: `{}` obstacles with {} pedestrians, {} episodes each.",
            preset_name(&e.sweep.scenario),
            counts.join(", "),
            e.sweep.episodes
        );
    }
    let _ = writeln!(
        s,
        "\nEach entry: mean ± SD over the seeds present; in brackets the 95% confidence \
         half-width of the mean and Welch's two-sided p against the reference `{}` (– where \
         a group has fewer than two seeds or neither varies). SR: success rate, SPL: success \
         weighted by path length, CR: share of episodes with a contact with a pedestrian. The \
         paper's columns are its Table numbers (mean ± SD, N = 5) where the file gives them. \
         Below a scenario's table, where its evaluations record them: the mean episode length, \
         the metres walked, the steps in contact with a pedestrian per metre walked and the \
         shares of episodes ended by a STOP away from the goal and by the time limit, since a \
         policy that stops early or turns in place has a low CR too. An entry resting on \
         fewer seeds than its row (a measure older result folders lack) says how many.\n",
        spec.reference()
    );
    s
}

fn scenario_table(
    spec: &ExperimentSpec,
    results: &Collected,
    family: &str,
    scenario: &str,
) -> String {
    let headline = scenario == preset_name(&spec.eval.headline);
    let paper = headline && spec.methods.iter().any(|m| m.paper.contains_key(family));
    let mut s = format!(
        "### {scenario}{}\n\n",
        if headline { " (headline)" } else { "" }
    );
    let metrics = Metric::ALL.map(Measure::from);
    let mut header = column_names(&metrics);
    if paper {
        header.extend(Metric::ALL.map(|m| format!("paper {}", m.label())));
    }
    s += &row(&header);
    s += &row(&vec!["---".to_string(); header.len()]);
    for m in &spec.methods {
        let mut cells = method_cells(spec, results, m, family, scenario, &metrics);
        if paper {
            let numbers = m.paper.get(family);
            for metric in Metric::ALL {
                let value = numbers.and_then(|p| p.get(metric));
                cells.push(value.map_or("–".into(), |v| format!("{:.3} ± {:.3}", v.mean, v.sd)));
            }
        }
        s += &row(&cells);
    }
    s.push('\n');
    s + &episodes_table(spec, results, family, scenario)
}

/// How the episodes went, where any cell's evaluation says: a policy that stops early or turns
/// in place has a low CR too.
fn episodes_table(
    spec: &ExperimentSpec,
    results: &Collected,
    family: &str,
    scenario: &str,
) -> String {
    let measures = Measure::EPISODES;
    let recorded = |m: &Method| {
        !results
            .values(&m.name, family, scenario, measures[0])
            .is_empty()
    };
    if !spec.methods.iter().any(recorded) {
        return String::new();
    }
    let header = column_names(&measures);
    let mut s = row(&header) + &row(&vec!["---".to_string(); header.len()]);
    for m in &spec.methods {
        s += &row(&method_cells(spec, results, m, family, scenario, &measures));
    }
    s.push('\n');
    s
}

fn column_names(measures: &[Measure]) -> Vec<String> {
    let mut header = vec!["method".to_string(), "seeds".to_string()];
    header.extend(measures.iter().map(|m| m.label().to_string()));
    header
}

/// A method's name, the seeds that have the first of `measures`, and an entry per measure.
fn method_cells(
    spec: &ExperimentSpec,
    results: &Collected,
    m: &Method,
    family: &str,
    scenario: &str,
    measures: &[Measure],
) -> Vec<String> {
    let reference = spec.reference();
    let is_ref = m.name == reference;
    let n = results.values(&m.name, family, scenario, measures[0]).len();
    let label = if is_ref {
        format!("{} (reference)", m.name)
    } else {
        m.name.clone()
    };
    let mut cells = vec![label, format!("{n}/{}", spec.seeds.len())];
    for &measure in measures {
        let entry = results.entry(&m.name, reference, family, scenario, measure);
        let text = entry.map(|e| entry_cell(&e, is_ref, measure.decimals(), n));
        cells.push(text.unwrap_or_else(|| "–".into()));
    }
    cells
}

pub(super) fn row(cells: &[String]) -> String {
    format!("| {} |\n", cells.join(" | "))
}

/// An entry in a row whose seed count is `row_seeds`: an entry resting on fewer seeds (a
/// measure older result folders do not record) says how many, since its SD and interval are
/// of those alone.
fn entry_cell(e: &Entry, reference: bool, decimals: usize, row_seeds: usize) -> String {
    let text = format_entry(e, reference, decimals);
    match e.summary.n {
        n if n == row_seeds => text,
        1 => format!("{text} (1 seed)"),
        n => format!("{text} ({n} seeds)"),
    }
}

/// `0.752 ± 0.023 [±0.029, p 0.012]` (with `decimals` 3); the reference has no p. A single
/// seed has no SD: `0.695 ± – [±–, p –]`.
fn format_entry(e: &Entry, reference: bool, decimals: usize) -> String {
    let (sd, ci) = match e.summary.n {
        0 | 1 => ("–".into(), "±–".into()),
        _ => (
            format!("{:.decimals$}", e.summary.sd),
            format!("±{:.decimals$}", e.summary.ci95),
        ),
    };
    let p = match (reference, &e.welch) {
        (true, _) => String::new(),
        (false, Some(w)) => format!(", p {}", format_p(w.p_two_sided)),
        (false, None) => ", p –".into(),
    };
    format!("{:.decimals$} ± {sd} [{ci}{p}]", e.summary.mean)
}

pub(super) fn format_p(p: f64) -> String {
    if p < 0.001 {
        "< 0.001".into()
    } else {
        format!("{p:.3}")
    }
}

/// Per method and family: the seeds present and the commits their results came from.
fn cells_table(spec: &ExperimentSpec, results: &Collected) -> String {
    let mut s = String::from("## Cells\n\n");
    s += &row(&["method", "family", "seeds present", "commits"].map(String::from));
    s += &row(&vec!["---".to_string(); 4]);
    for m in &spec.methods {
        for family in spec.families.keys() {
            let cells = results.cells(&m.name, family);
            let seeds: Vec<String> = cells.iter().map(|c| c.info.seed.to_string()).collect();
            let mut commits: Vec<String> = cells
                .iter()
                .map(|c| {
                    let short = c
                        .info
                        .commit
                        .commit
                        .as_deref()
                        .map_or("unknown", |h| &h[..h.len().min(10)]);
                    let dirty = if c.info.commit.dirty == Some(true) {
                        " (dirty)"
                    } else {
                        ""
                    };
                    format!("`{short}`{dirty}")
                })
                .collect();
            commits.sort();
            commits.dedup();
            let present = if seeds.is_empty() {
                format!("0/{}", spec.seeds.len())
            } else {
                format!(
                    "{}/{} ({})",
                    seeds.len(),
                    spec.seeds.len(),
                    seeds.join(", ")
                )
            };
            let name = match &m.results_from {
                Some(from) => format!("{} (= {from})", m.name),
                None => m.name.clone(),
            };
            s += &row(&[
                name,
                family.clone(),
                present,
                if commits.is_empty() {
                    "–".into()
                } else {
                    commits.join(", ")
                },
            ]);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::summarize;

    #[test]
    fn a_single_seed_has_a_mean_and_no_spread() {
        let one = Entry {
            summary: summarize(&[0.695]),
            welch: None,
        };
        assert_eq!(format_entry(&one, false, 3), "0.695 ± – [±–, p –]");
        let two = Entry {
            summary: summarize(&[0.7, 0.8]),
            welch: None,
        };
        assert_eq!(format_entry(&two, true, 3), "0.750 ± 0.071 [±0.635]");
    }

    #[test]
    fn an_entry_on_fewer_seeds_than_its_row_says_how_many() {
        let two = Entry {
            summary: summarize(&[0.7, 0.8]),
            welch: None,
        };
        assert_eq!(entry_cell(&two, true, 3, 2), "0.750 ± 0.071 [±0.635]");
        assert_eq!(
            entry_cell(&two, true, 3, 5),
            "0.750 ± 0.071 [±0.635] (2 seeds)"
        );
    }
}
