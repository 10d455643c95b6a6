//! `causa simulate --html REPORT.html`: one self-contained HTML file with the
//! model summary (sizes, phase timings, solver statistics), SVG plots drawn
//! with plotters (the states by default, `--plot a,b` chosen signals,
//! `--plot-all` every signal), and the parameter table.
//!
//! Invariant: the file loads nothing (no scripts, styles, fonts or images
//! from elsewhere) and runs no script: its Content-Security-Policy is
//! `default-src 'none'` with inline styles only, and every piece of model
//! text (names, descriptions, units, messages) is HTML-escaped, also inside
//! the SVGs (plotters escapes the text it draws).

use causa_ide::results::{self, Kind, ParameterInfo, VariableInfo};
use causa_ide::simulate::{SimResult, SimulationRun};
use plotters::prelude::*;
use serde_json::Value;
use std::fmt::Write as _;

/// Without `--plot`/`--plot-all`, at most this many states are plotted.
pub const DEFAULT_PLOT_CAP: usize = 24;
/// A series longer than this is thinned (min/max per bucket) before drawing.
const MAX_POINTS: usize = 2000;
const WIDTH: u32 = 760;
const HEIGHT: u32 = 250;

/// Which signals to plot.
#[derive(Clone, Debug, PartialEq)]
pub enum PlotChoice {
    /// The states (or, without states, the first signals), up to
    /// [`DEFAULT_PLOT_CAP`].
    Default,
    /// These signals, in this order.
    Chosen(Vec<String>),
    /// Every signal except parameters and constants.
    All,
}

/// The model text the report shows, gathered by the caller.
pub struct ReportInput<'a> {
    pub model: &'a str,
    pub description: Option<&'a str>,
    /// The `--report` JSON (phases, sizes, solver, error).
    pub summary: &'a Value,
    pub run: &'a SimulationRun,
    pub variables: Vec<VariableInfo>,
    pub parameters: Vec<ParameterInfo>,
}

/// Builds the inputs from a run; `flat` supplies units and descriptions.
pub fn input<'a>(
    run: &'a SimulationRun,
    model: &'a str,
    summary: &'a Value,
    flat: Option<&'a causa_ide::FlatResult>,
) -> ReportInput<'a> {
    let flat_model = flat.and_then(|f| f.model.as_ref());
    let names: &[String] = run.result.as_ref().map_or(&[], |r| &r.names);
    ReportInput {
        model,
        description: flat_model.and_then(|m| m.description.as_deref()),
        summary,
        run,
        variables: results::variables(run, names, flat_model),
        parameters: results::parameters(run, flat_model),
    }
}

/// Renders the report. Fails (a usage error) when `--plot` names a signal
/// the result does not have.
pub fn render(input: &ReportInput, choice: &PlotChoice) -> Result<String, String> {
    let plots = match &input.run.result {
        Some(result) => pick(result, &input.variables, choice)?,
        None => Plots::default(),
    };
    let mut h = String::with_capacity(64 * 1024);
    let title = format!("{} — Causa simulation report", input.model);
    h.push_str("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n");
    h.push_str(
        "<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; style-src 'unsafe-inline'\">\n",
    );
    h.push_str("<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n");
    let _ = writeln!(h, "<title>{}</title>", esc(&title));
    h.push_str(STYLE);
    h.push_str("</head>\n<body>\n<header>\n");
    let _ = writeln!(h, "<h1>{}</h1>", esc(input.model));
    if let Some(d) = input.description.filter(|d| !d.is_empty()) {
        let _ = writeln!(h, "<p class=\"description\">{}</p>", esc(d));
    }
    let ok = input.run.ok();
    let _ = writeln!(
        h,
        "<p class=\"status {}\">{} · Causa {}</p>",
        if ok { "ok" } else { "failed" },
        if ok {
            "Simulation succeeded"
        } else {
            "Simulation failed"
        },
        esc(env!("CARGO_PKG_VERSION")),
    );
    h.push_str("</header>\n");

    summary(&mut h, input);
    if let Some(error) = input.summary.get("error") {
        error_section(&mut h, error);
    }
    if let Some(result) = &input.run.result {
        plot_section(&mut h, result, &plots, &input.variables);
    }
    parameter_section(&mut h, &input.parameters);
    h.push_str("</body>\n</html>\n");
    Ok(h)
}

#[derive(Default)]
struct Plots {
    /// Column indices into the result.
    columns: Vec<usize>,
    /// How many signals the default choice left out.
    left_out: usize,
    /// What was plotted ("states", "chosen signals", ...).
    what: &'static str,
}

fn pick(result: &SimResult, vars: &[VariableInfo], choice: &PlotChoice) -> Result<Plots, String> {
    let plottable = |j: &usize| {
        !matches!(
            vars.get(*j).map(|v| v.kind),
            Some(Kind::Parameter | Kind::Constant)
        )
    };
    match choice {
        PlotChoice::Chosen(names) => {
            let mut columns = Vec::new();
            for name in names {
                match result.names.iter().position(|n| n == name) {
                    Some(j) => columns.push(j),
                    None => return Err(format!("--plot: no signal named `{name}`")),
                }
            }
            Ok(Plots {
                columns,
                left_out: 0,
                what: "chosen signals",
            })
        }
        PlotChoice::All => Ok(Plots {
            columns: (0..result.names.len()).filter(plottable).collect(),
            left_out: 0,
            what: "all signals",
        }),
        PlotChoice::Default => {
            let states: Vec<usize> = (0..result.names.len())
                .filter(|&j| vars.get(j).map(|v| v.kind) == Some(Kind::State))
                .collect();
            let (all, what) = if states.is_empty() {
                (
                    (0..result.names.len()).filter(plottable).collect(),
                    "signals",
                )
            } else {
                (states, "states")
            };
            let left_out = all.len().saturating_sub(DEFAULT_PLOT_CAP);
            Ok(Plots {
                columns: all.into_iter().take(DEFAULT_PLOT_CAP).collect(),
                left_out,
                what,
            })
        }
    }
}

fn summary(h: &mut String, input: &ReportInput) {
    let s = input.summary;
    h.push_str("<section id=\"summary\">\n<h2>Summary</h2>\n<div class=\"cards\">\n");
    if let Some(c) = &input.run.config {
        let mut rows = vec![
            ("start", num(c.start)),
            ("stop", num(c.stop)),
            (
                "interval",
                c.interval.map_or_else(|| "solver steps".to_owned(), num),
            ),
            ("tolerance", num(c.tolerance)),
        ];
        if let Some(r) = &input.run.result {
            rows.push(("output points", r.len().to_string()));
            rows.push(("signals", r.names.len().to_string()));
        }
        kv_table(h, "Experiment", &rows);
    }
    if let Some(sizes) = s.get("sizes").and_then(Value::as_object) {
        let rows: Vec<(&str, String)> = sizes
            .iter()
            .map(|(k, v)| (k.as_str(), value_text(v)))
            .collect();
        kv_table(h, "Sizes", &rows);
    }
    if let Some(solver) = s.get("solver").and_then(Value::as_object) {
        let rows: Vec<(&str, String)> = solver
            .iter()
            .map(|(k, v)| (k.as_str(), value_text(v)))
            .collect();
        kv_table(h, "Solver", &rows);
    }
    h.push_str("</div>\n");
    if let Some(phases) = s.get("phases").and_then(Value::as_array) {
        h.push_str("<table class=\"phases\">\n<caption>Phases</caption>\n<thead><tr><th>phase</th><th>status</th><th class=\"num\">seconds</th></tr></thead>\n<tbody>\n");
        let mut total = 0.0;
        for p in phases {
            let seconds = p["seconds"].as_f64().unwrap_or(0.0);
            total += seconds;
            let ok = p["ok"].as_bool().unwrap_or(false);
            let _ = writeln!(
                h,
                "<tr><td>{}</td><td class=\"{}\">{}</td><td class=\"num\">{:.4}</td></tr>",
                esc(p["phase"].as_str().unwrap_or("?")),
                if ok { "ok" } else { "failed" },
                if ok { "ok" } else { "failed" },
                seconds
            );
        }
        let _ = writeln!(
            h,
            "</tbody>\n<tfoot><tr><td>total</td><td></td><td class=\"num\">{total:.4}</td></tr></tfoot>\n</table>"
        );
    }
    h.push_str("</section>\n");
}

fn kv_table(h: &mut String, caption: &str, rows: &[(&str, String)]) {
    let _ = writeln!(
        h,
        "<table class=\"kv\">\n<caption>{}</caption>\n<tbody>",
        esc(caption)
    );
    for (k, v) in rows {
        let _ = writeln!(
            h,
            "<tr><th>{}</th><td class=\"num\">{}</td></tr>",
            esc(&k.replace('_', " ")),
            esc(v)
        );
    }
    h.push_str("</tbody>\n</table>\n");
}

fn error_section(h: &mut String, error: &Value) {
    h.push_str("<section id=\"error\">\n<h2>Error</h2>\n<p>");
    let _ = write!(
        h,
        "<strong>{}</strong> in the {} phase: {}",
        esc(error["code"].as_str().unwrap_or("")),
        esc(error["phase"].as_str().unwrap_or("?")),
        esc(error["message"].as_str().unwrap_or(""))
    );
    if let Some(file) = error["file"].as_str() {
        let _ = write!(
            h,
            "<br><code>{}:{}:{}</code>",
            esc(file),
            error["line"].as_u64().unwrap_or(0),
            error["column"].as_u64().unwrap_or(0)
        );
    }
    h.push_str("</p>\n</section>\n");
}

fn plot_section(h: &mut String, result: &SimResult, plots: &Plots, vars: &[VariableInfo]) {
    h.push_str("<section id=\"plots\">\n<h2>Plots</h2>\n");
    let _ = write!(
        h,
        "<p class=\"note\">{} {}",
        plots.columns.len(),
        plots.what
    );
    if plots.left_out > 0 {
        let _ = write!(
            h,
            "; {} more not shown (choose with <code>--plot a,b</code> or use <code>--plot-all</code>)",
            plots.left_out
        );
    }
    h.push_str(".</p>\n");
    for (k, &j) in plots.columns.iter().enumerate() {
        let name = &result.names[j];
        let info = vars.get(j);
        let unit = info.and_then(|v| v.unit.as_deref());
        let _ = write!(
            h,
            "<figure class=\"plot\" id=\"plot-{}\">\n<figcaption><code>{}</code>",
            k + 1,
            esc(name)
        );
        if let Some(u) = unit {
            let _ = write!(h, " <span class=\"unit\">[{}]</span>", esc(u));
        }
        if let Some(d) = info.and_then(|v| v.description.as_deref()) {
            let _ = write!(h, " <span class=\"desc\">{}</span>", esc(d));
        }
        h.push_str("</figcaption>\n");
        match svg_plot(result, j, unit, PALETTE[k % PALETTE.len()]) {
            Ok(svg) => h.push_str(&svg),
            Err(e) => {
                let _ = write!(h, "<p class=\"failed\">plot failed: {}</p>", esc(&e));
            }
        }
        h.push_str("</figure>\n");
    }
    h.push_str("</section>\n");
}

fn parameter_section(h: &mut String, params: &[ParameterInfo]) {
    h.push_str("<section id=\"parameters\">\n<h2>Parameters</h2>\n");
    if params.is_empty() {
        h.push_str("<p class=\"note\">The model has no parameters.</p>\n</section>\n");
        return;
    }
    h.push_str("<table class=\"params\">\n<thead><tr><th>name</th><th class=\"num\">value</th><th>unit</th><th>description</th></tr></thead>\n<tbody>\n");
    for p in params {
        let _ = writeln!(
            h,
            "<tr><td><code>{}</code></td><td class=\"num\">{}</td><td>{}</td><td>{}</td></tr>",
            esc(&p.name),
            esc(&num(p.value)),
            esc(p.unit.as_deref().unwrap_or("")),
            esc(p.description.as_deref().unwrap_or(""))
        );
    }
    h.push_str("</tbody>\n</table>\n</section>\n");
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// One time plot of column `j` as an inline `<svg>`.
fn svg_plot(
    result: &SimResult,
    j: usize,
    unit: Option<&str>,
    color: RGBColor,
) -> Result<String, String> {
    let points: Vec<(f64, f64)> = (0..result.len())
        .map(|k| (result.time[k], result.value(k, j)))
        .collect();
    let points = thin(&points, MAX_POINTS);
    let (t0, t1) = range(points.iter().map(|p| p.0), false);
    let (y0, y1) = range(points.iter().map(|p| p.1), true);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .margin(12)
            .x_label_area_size(38)
            .y_label_area_size(72)
            .build_cartesian_2d(t0..t1, y0..y1)
            .map_err(|e| e.to_string())?;
        let y_desc = unit.map(|u| format!("[{u}]")).unwrap_or_default();
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .y_desc(y_desc)
            .x_labels(8)
            .y_labels(6)
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .label_style(("sans-serif", 14).into_font().color(&RGBColor(60, 60, 60)))
            .light_line_style(RGBColor(246, 246, 246))
            .bold_line_style(RGBColor(210, 210, 210))
            .draw()
            .map_err(|e| e.to_string())?;
        // A non-finite value breaks the line.
        for segment in points.split(|p| !p.1.is_finite()) {
            if segment.is_empty() {
                continue;
            }
            chart
                .draw_series(LineSeries::new(
                    segment.iter().copied(),
                    color.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// At most about `max` points keeping each bucket's first, min, max and
/// last point, so spikes and events stay visible.
fn thin(points: &[(f64, f64)], max: usize) -> Vec<(f64, f64)> {
    if points.len() <= max {
        return points.to_vec();
    }
    let buckets = (max / 4).max(1);
    let size = points.len().div_ceil(buckets);
    let mut out = Vec::with_capacity(max);
    for chunk in points.chunks(size) {
        let mut keep: Vec<usize> = vec![0, chunk.len() - 1];
        let finite = chunk.iter().enumerate().filter(|(_, p)| p.1.is_finite());
        if let Some((i, _)) = finite.clone().min_by(|a, b| a.1.1.total_cmp(&b.1.1)) {
            keep.push(i);
        }
        if let Some((i, _)) = finite.max_by(|a, b| a.1.1.total_cmp(&b.1.1)) {
            keep.push(i);
        }
        keep.sort_unstable();
        keep.dedup();
        out.extend(keep.into_iter().map(|i| chunk[i]));
    }
    out
}

/// The finite range of `values`, widened when empty or flat; `pad` adds 5 %.
fn range(values: impl Iterator<Item = f64>, pad: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return (0.0, 1.0);
    }
    if hi - lo <= f64::EPSILON * lo.abs().max(hi.abs()).max(1e-300) {
        let d = if lo == 0.0 { 1.0 } else { lo.abs() * 0.1 };
        return (lo - d, hi + d);
    }
    if pad {
        let d = (hi - lo) * 0.05;
        (lo - d, hi + d)
    } else {
        (lo, hi)
    }
}

/// An axis tick: short, without float noise.
fn tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return "0".to_owned();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return format!("{v:.2e}");
    }
    let s = format!("{v:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_owned()
    } else {
        s.to_owned()
    }
}

/// A number for the tables: the shortest text that reads back exactly.
fn num(v: f64) -> String {
    let a = v.abs();
    if v.is_finite() && a != 0.0 && !(1e-3..1e7).contains(&a) {
        format!("{v:e}")
    } else if v.is_finite() {
        format!("{v}")
    } else {
        "—".to_owned()
    }
}

fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Null => "—".to_owned(),
        other => other.to_string(),
    }
}

/// HTML-escapes text for element content and quoted attribute values.
pub fn esc(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for c in text.chars() {
        match c {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&#39;"),
            c => out.push(c),
        }
    }
    out
}

const STYLE: &str = r#"<style>
:root { color-scheme: light; --fg: #1f2328; --muted: #59636e; --line: #d1d9e0; --bg-alt: #f6f8fa; }
* { box-sizing: border-box; }
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", sans-serif; color: var(--fg); margin: 0 auto; max-width: 1100px; padding: 24px; }
h1 { font-size: 1.6em; margin: 0 0 4px; word-break: break-all; }
h2 { font-size: 1.25em; border-bottom: 1px solid var(--line); padding-bottom: 4px; margin-top: 32px; }
code { font-family: ui-monospace, "SFMono-Regular", Menlo, monospace; font-size: 0.92em; }
.description, .note { color: var(--muted); margin: 4px 0; }
.status { font-weight: 600; margin: 4px 0; }
.ok { color: #1a7f37; } .failed { color: #cf222e; }
.cards { display: flex; flex-wrap: wrap; gap: 16px; align-items: flex-start; }
table { border-collapse: collapse; margin: 8px 0; }
caption { text-align: left; font-weight: 600; padding: 4px 0; }
th, td { border: 1px solid var(--line); padding: 3px 10px; text-align: left; vertical-align: top; }
thead th, .kv th { background: var(--bg-alt); font-weight: 600; }
.num { text-align: right; font-variant-numeric: tabular-nums; }
.params { width: 100%; }
.params td:first-child { word-break: break-all; }
#error p { background: #ffebe9; border: 1px solid #ff818266; padding: 8px 12px; border-radius: 6px; }
.plot { margin: 16px 0; break-inside: avoid; }
.plot figcaption { margin-bottom: 4px; }
.plot .unit { color: var(--muted); }
.plot .desc { color: var(--muted); margin-left: 8px; }
.plot svg { display: block; max-width: 100%; height: auto; border: 1px solid var(--line); border-radius: 4px; }
</style>
"#;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escapes_markup() {
        assert_eq!(
            esc("<script>a&'b\"</script>"),
            "&lt;script&gt;a&amp;&#39;b&quot;&lt;/script&gt;"
        );
    }

    #[test]
    fn thinning_keeps_extremes_and_ends() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|k| (k as f64, if k == 5_003 { 100.0 } else { 0.0 }))
            .collect();
        let thin = thin(&pts, 400);
        assert!(thin.len() <= 400, "{}", thin.len());
        assert_eq!(thin.first(), pts.first());
        assert_eq!(thin.last(), pts.last());
        assert!(thin.iter().any(|p| p.1 == 100.0));
    }

    #[test]
    fn ranges_and_ticks() {
        assert_eq!(range([2.0, 2.0].into_iter(), true), (1.8, 2.2));
        assert_eq!(range(std::iter::empty(), true), (0.0, 1.0));
        assert_eq!(range([0.0, 10.0, f64::NAN].into_iter(), false), (0.0, 10.0));
        assert_eq!(tick(0.30000000000000004), "0.3");
        assert_eq!(tick(-2.0), "-2");
        assert_eq!(tick(1.5e-7), "1.50e-7");
        assert_eq!(num(1e-6), "1e-6");
        assert_eq!(num(0.25), "0.25");
        assert_eq!(num(f64::NAN), "—");
    }
}
