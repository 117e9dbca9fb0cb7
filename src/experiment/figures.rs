//! The report's figures, drawn with plotters' SVG backend: text stays SVG text (plotters'
//! built-in size estimate lays it out, so no font file or system font is read) and the bytes
//! depend only on the data. Three kinds, as the paper's: validation SR over env steps per
//! method (mean line, ± SD band; Fig. 2), CR per method and family with 95% CI bars on the
//! headline scenario (Fig. 3), and SR and CR against the number of pedestrians (the sweep).

use plotters::coord::ranged1d::Ranged;
use plotters::coord::Shift;
use plotters::prelude::*;

use super::report::preset_name;
use super::spec::{ExperimentSpec, Metric};
use super::table::{band, sweep_curves, val_curves, Collected};
use crate::stats::Summary;

/// One figure: its file name (in the report's figure folder), title and SVG text.
pub struct Figure {
    pub file: String,
    pub title: String,
    pub svg: String,
}

/// Wide enough to read at a README's width without scaling the text down much.
const SIZE: (u32, u32) = (800, 480);

/// Tableau 10: distinguishable, and readable on white.
const PALETTE: [RGBColor; 10] = [
    RGBColor(0x4e, 0x79, 0xa7),
    RGBColor(0xf2, 0x8e, 0x2b),
    RGBColor(0xe1, 0x57, 0x59),
    RGBColor(0x76, 0xb7, 0xb2),
    RGBColor(0x59, 0xa1, 0x4f),
    RGBColor(0xed, 0xc9, 0x48),
    RGBColor(0xb0, 0x7a, 0xa1),
    RGBColor(0xff, 0x9d, 0xa7),
    RGBColor(0x9c, 0x75, 0x5f),
    RGBColor(0xba, 0xb0, 0xac),
];

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

type Result<T> = std::result::Result<T, String>;

fn err<E: std::error::Error>(e: E) -> String {
    e.to_string()
}

/// Every figure of the report, in the report's order.
pub fn all(spec: &ExperimentSpec, results: &Collected) -> Result<Vec<Figure>> {
    let mut figs = Vec::new();
    for family in spec.families.keys() {
        figs.push(Figure {
            file: format!("val_sr_{family}.svg"),
            title: format!("Validation SR over training, {family}"),
            svg: svg(|root| validation(root, spec, results, family))?,
        });
    }
    let headline = preset_name(&spec.eval.headline);
    figs.push(Figure {
        file: "cr.svg".into(),
        title: format!("CR per method and family ({headline}), 95% CI"),
        svg: svg(|root| collision_bars(root, spec, results, &headline))?,
    });
    if !spec.eval.sweep.counts.is_empty() {
        for family in spec.families.keys() {
            figs.push(Figure {
                file: format!("sweep_{family}.svg"),
                title: format!("SR and CR against the number of pedestrians, {family}"),
                svg: svg(|root| sweep(root, spec, results, family))?,
            });
        }
    }
    Ok(figs)
}

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;

fn svg(draw: impl FnOnce(&Area) -> Result<()>) -> Result<String> {
    let mut text = String::new();
    {
        let root = SVGBackend::with_string(&mut text, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        draw(&root)?;
        root.present().map_err(err)?;
    }
    Ok(text)
}

fn caption_font() -> TextStyle<'static> {
    ("sans-serif", 22).into_font().into()
}

fn label_font() -> TextStyle<'static> {
    ("sans-serif", 16).into_font().into()
}

/// A plotted series: label, colour index, points (x, summary over seeds).
type Series = (String, usize, Vec<(f64, Summary)>);

/// A line per series with a shaded ± SD band, on numeric axes, with a legend.
struct Lines<'s> {
    caption: String,
    x_desc: &'s str,
    y_desc: &'s str,
    x_max: f64,
    /// Decimals of the x axis's numbers.
    x_decimals: usize,
    series: Vec<Series>,
    /// Shown inside the plot when no series has a point.
    empty_note: &'s str,
}

impl Lines<'_> {
    fn draw(&self, area: &Area, x_scale: f64) -> Result<()> {
        let mut chart = ChartBuilder::on(area)
            .caption(&self.caption, caption_font())
            .margin(12)
            .margin_right(28)
            .x_label_area_size(48)
            .y_label_area_size(60)
            .build_cartesian_2d(0.0..(self.x_max / x_scale).max(1.0), 0.0..1.0)
            .map_err(err)?;
        let x_label = |v: &f64| format!("{v:.*}", self.x_decimals);
        chart
            .configure_mesh()
            .x_label_formatter(&x_label)
            .x_desc(self.x_desc)
            .y_desc(self.y_desc)
            .label_style(label_font())
            .axis_desc_style(label_font())
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(err)?;
        let mut any = false;
        for (label, c, points) in &self.series {
            if points.is_empty() {
                continue;
            }
            any = true;
            let col = color(*c);
            let upper = points
                .iter()
                .map(|(x, s)| (x / x_scale, (s.mean + s.sd).min(1.0)));
            let lower = points
                .iter()
                .rev()
                .map(|(x, s)| (x / x_scale, (s.mean - s.sd).max(0.0)));
            chart
                .draw_series(std::iter::once(Polygon::new(
                    upper.chain(lower).collect::<Vec<_>>(),
                    col.mix(0.2).filled(),
                )))
                .map_err(err)?;
            let line = points.iter().map(|(x, s)| (x / x_scale, s.mean));
            chart
                .draw_series(LineSeries::new(line.clone(), col.stroke_width(2)))
                .map_err(err)?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 20, y)], col.stroke_width(2)));
            chart
                .draw_series(line.map(|p| Circle::new(p, 3, col.filled())))
                .map_err(err)?;
        }
        if any {
            legend(&mut chart)?;
        } else {
            note(area, self.empty_note)?;
        }
        Ok(())
    }
}

fn legend<'a, X: Ranged, Y: Ranged>(
    chart: &mut ChartContext<'a, SVGBackend<'a>, Cartesian2d<X, Y>>,
) -> Result<()> {
    chart
        .configure_series_labels()
        .label_font(label_font())
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK.mix(0.4))
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(err)
}

/// A line of text in the middle of the figure.
fn note(area: &Area, text: &str) -> Result<()> {
    let (w, h) = area.dim_in_pixel();
    let style = label_font().pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Center,
    ));
    area.draw(&Text::new(text, (w as i32 / 2, h as i32 / 2), style))
        .map_err(err)
}

/// Env steps in millions when the runs are that long, else in thousands; the decimals the
/// axis needs.
fn steps_scale(max: f64) -> (f64, &'static str, usize) {
    if max >= 1e6 {
        (1e6, "env steps (millions)", 1)
    } else {
        (1e3, "env steps (thousands)", 0)
    }
}

fn validation(area: &Area, spec: &ExperimentSpec, results: &Collected, family: &str) -> Result<()> {
    let series: Vec<_> = spec
        .methods
        .iter()
        .enumerate()
        .map(|(i, m)| {
            (
                m.name.clone(),
                i,
                band(&val_curves(results.cells(&m.name, family))),
            )
        })
        .collect();
    let x_max = max_x(&series);
    let (scale, x_desc, x_decimals) = steps_scale(x_max);
    let n = spec.seeds.len();
    Lines {
        caption: format!("Validation SR, {family} (mean ± SD over seeds, N ≤ {n})"),
        x_desc,
        y_desc: "success rate",
        x_max,
        x_decimals,
        series,
        empty_note: "no validation rows (val/sr) in these results",
    }
    .draw(area, scale)
}

fn max_x(series: &[Series]) -> f64 {
    series
        .iter()
        .flat_map(|(_, _, p)| p.iter().map(|(x, _)| *x))
        .fold(0.0, f64::max)
}

fn sweep(area: &Area, spec: &ExperimentSpec, results: &Collected, family: &str) -> Result<()> {
    let panels = area.split_evenly((1, 2));
    for (panel, metric) in panels.iter().zip([Metric::Sr, Metric::Cr]) {
        let series: Vec<_> = spec
            .methods
            .iter()
            .enumerate()
            .map(|(i, m)| {
                let cells = results.cells(&m.name, family);
                (m.name.clone(), i, band(&sweep_curves(cells, metric)))
            })
            .collect();
        let x_max = spec.eval.sweep.counts.iter().copied().max().unwrap_or(0) as f64;
        let y_desc = match metric {
            Metric::Cr => "collision rate (share of episodes)",
            _ => "success rate",
        };
        Lines {
            caption: format!("{}, {family} (mean ± SD)", metric.label()),
            x_desc: "pedestrians",
            y_desc,
            x_max,
            x_decimals: 0,
            series,
            empty_note: "no results",
        }
        .draw(panel, 1.0)?;
    }
    Ok(())
}

/// Methods on the x axis, one bar per family (mean CR) with its 95% CI.
fn collision_bars(
    area: &Area,
    spec: &ExperimentSpec,
    results: &Collected,
    scenario: &str,
) -> Result<()> {
    let names: Vec<String> = spec.methods.iter().map(|m| m.name.clone()).collect();
    let n = names.len();
    let families: Vec<&String> = spec.families.keys().collect();
    // Each method owns SLOT units of an integer axis (plotters' f64 axis takes no key points
    // of our own); its bars share the middle 80 %.
    const SLOT: i32 = 100;
    let x =
        (0..SLOT * n as i32).with_key_points((0..n as i32).map(|i| i * SLOT + SLOT / 2).collect());
    let mut chart = ChartBuilder::on(area)
        .caption(
            format!("Collision rate, {scenario} (mean and 95% CI over seeds)"),
            caption_font(),
        )
        .margin(12)
        .x_label_area_size(48)
        .y_label_area_size(60)
        .build_cartesian_2d(x, 0.0..1.0)
        .map_err(err)?;
    let label_of = |v: &i32| {
        let i = (v / SLOT) as usize;
        if v % SLOT == SLOT / 2 && i < n {
            names[i].clone()
        } else {
            String::new()
        }
    };
    chart
        .configure_mesh()
        .disable_x_mesh()
        .x_desc("method")
        .y_desc("collision rate (share of episodes)")
        .x_label_formatter(&label_of)
        .label_style(label_font())
        .axis_desc_style(label_font())
        .light_line_style(WHITE.mix(0.0))
        .draw()
        .map_err(err)?;
    let width = SLOT * 8 / 10 / families.len().max(1) as i32;
    for (f, family) in families.iter().enumerate() {
        let col = color(f);
        let mut bars = Vec::new();
        let mut whiskers = Vec::new();
        for (i, m) in names.iter().enumerate() {
            let Some(e) = results.entry(m, spec.reference(), family, scenario, Metric::Cr) else {
                continue;
            };
            let left = i as i32 * SLOT + SLOT / 10 + f as i32 * width;
            let s = e.summary;
            bars.push(Rectangle::new(
                [(left + width / 10, 0.0), (left + width * 9 / 10, s.mean)],
                col.mix(0.85).filled(),
            ));
            if s.ci95.is_finite() {
                whiskers.push(ErrorBar::new_vertical(
                    left + width / 2,
                    (s.mean - s.ci95).max(0.0),
                    s.mean,
                    (s.mean + s.ci95).min(1.0),
                    BLACK.stroke_width(2),
                    10,
                ));
            }
        }
        chart
            .draw_series(bars)
            .map_err(err)?
            .label(family.as_str())
            .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 16, y + 6)], col.filled()));
        chart.draw_series(whiskers).map_err(err)?;
    }
    legend(&mut chart)
}
