//! `plahx report DIR`: a sweep directory's results as `report.md`, CSV tables and figures
//! (SVG and PNG).
//!
//! What it shows: every planner side by side per domain (success, time, cost, with 95 %
//! intervals over seeds); for each grid parameter with several values (N_pop, l_max, islands,
//! …) the plahx jobs' success, time, cost, |Ā^(i)|, PSCR and population share per domain
//! against it — with `population` and `max_subspace` in the grid these are the paper's
//! Figures 3–4; the paper's Tables 3–4 (|A|, |Ā^(i)| and CPU time per domain, its published
//! figures beside); and the jobs that failed, with their reasons.

mod paper;
pub mod plots;
pub mod stats;

use super::sweep::results::{self, ResultLine};
use super::Exit;
use clap::Args;
use stats::{Interval, Metric, Series, METRICS};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
#[command(after_help = "\
Writes into DIR: report.md, planners.csv, by-KEY.csv (one per grid parameter), and \
fig-planners.{svg,png}, fig-KEY.{svg,png}. Figures need a TrueType font (DejaVu Sans from \
fonts-dejavu-core, or PLAHX_FONT=FILE.ttf).")]
pub struct ReportArgs {
    /// A sweep's output directory (results*.jsonl).
    dir: PathBuf,
    /// Print the tables as one JSON object on stdout too.
    #[arg(long)]
    json: bool,
}

pub fn run(a: ReportArgs) -> Exit {
    match write_report(&a.dir) {
        Ok(r) => {
            eprintln!("wrote {}", a.dir.join("report.md").display());
            if a.json {
                println!("{}", serde_json::to_string(&r).expect("reports serialise"));
            }
            Exit::Success
        }
        Err(ReportError::Input(e)) => {
            eprintln!("error: {e}");
            Exit::InputError
        }
        Err(ReportError::Output(e)) => {
            eprintln!("error: {e}");
            Exit::Failure
        }
    }
}

pub enum ReportError {
    Input(String),
    Output(String),
}

/// A metric's key and its series, per metric.
pub type MetricSeries = Vec<(String, Vec<Series>)>;

/// The report's tables, as `--json` prints them.
#[derive(serde::Serialize)]
pub struct Report {
    pub jobs: usize,
    pub planners: Vec<stats::PlannerRow>,
    /// Grid parameter → metric → series.
    pub parameters: Vec<(String, MetricSeries)>,
}

/// Reads `dir`'s results and writes every file of the report.
pub fn write_report(dir: &Path) -> Result<Report, ReportError> {
    let lines = results::per_job(results::read_all(dir).map_err(ReportError::Input)?);
    if lines.is_empty() {
        return Err(ReportError::Input(format!(
            "{} holds no results (results.jsonl from `plahx sweep --out {0}`)",
            dir.display()
        )));
    }
    let out = |e: std::io::Error, f: &Path| {
        ReportError::Output(format!("cannot write {}: {e}", f.display()))
    };
    let write = |name: &str, text: &str| {
        let f = dir.join(name);
        std::fs::write(&f, text).map_err(|e| out(e, &f))
    };
    let title = spec_title(dir).unwrap_or_else(|| format!("Sweep {}", dir.display()));
    let mut md = format!(
        "# {title}\n\n{} jobs in {}.\n\n",
        lines.len(),
        results::files(dir)
            .iter()
            .map(|f| f
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .into_owned())
            .collect::<Vec<_>>()
            .join(", ")
    );
    let planners = stats::planners(&lines);
    md += &planners_section(&planners);
    write("planners.csv", &planners_csv(&planners))?;
    plots::write(&planners_figure(&planners), &dir.join("fig-planners"))
        .map_err(ReportError::Output)?;
    md += "![planners](fig-planners.png)\n\n";
    md += &paper::section(&planners);
    let mut parameters = Vec::new();
    for key in grid_keys(&lines) {
        let mut per_metric = Vec::new();
        let mut categories = Vec::new();
        for m in METRICS {
            let (labels, series) = stats::by_parameter(&lines, &key, m);
            categories = labels;
            per_metric.push((m, series));
        }
        write(&format!("by-{key}.csv"), &parameter_csv(&key, &per_metric))?;
        md += &parameter_section(&key, &per_metric);
        let figure = plots::Figure {
            title: format!("PLAHX against {}", symbol(&key)),
            x_label: symbol(&key),
            categories,
            columns: 3,
            panels: per_metric
                .iter()
                .map(|(m, s)| plots::Panel {
                    title: format!("{} vs {}", m.label(), symbol(&key)),
                    y_label: m.label().to_string(),
                    series: s.clone(),
                })
                .collect(),
        };
        plots::write(&figure, &dir.join(format!("fig-{key}"))).map_err(ReportError::Output)?;
        let _ = writeln!(md, "![{key}](fig-{key}.png)\n");
        parameters.push((
            key,
            per_metric
                .into_iter()
                .map(|(m, s)| (m.key().to_string(), s))
                .collect(),
        ));
    }
    md += &failures_section(&lines);
    write("report.md", &md)?;
    Ok(Report {
        jobs: lines.len(),
        planners,
        parameters,
    })
}

fn spec_title(dir: &Path) -> Option<String> {
    let text = std::fs::read_to_string(dir.join("spec.toml")).ok()?;
    let t: toml::Table = toml::from_str(&text).ok()?;
    t.get("title")?.as_str().map(str::to_string)
}

/// The paper's symbol for a PlahxConfig key.
fn symbol(key: &str) -> String {
    match key {
        "population" => "N_pop".into(),
        "max_subspace" => "l_max".into(),
        "generations" => "M".into(),
        "stop_after" => "N_stop".into(),
        other => other.into(),
    }
}

/// Grid parameters of plahx jobs that take more than one value.
fn grid_keys(lines: &[ResultLine]) -> Vec<String> {
    let mut keys: Vec<String> = lines
        .iter()
        .filter(|l| l.planner == "plahx")
        .flat_map(|l| l.params.keys().cloned())
        .collect();
    keys.sort();
    keys.dedup();
    keys.retain(|k| {
        let mut v: Vec<String> = lines
            .iter()
            .filter_map(|l| l.params.get(k))
            .map(stats::value_text)
            .collect();
        v.sort();
        v.dedup();
        v.len() > 1
    });
    // N_pop and l_max first: the paper's figures.
    keys.sort_by_key(|k| match k.as_str() {
        "population" => 0,
        "max_subspace" => 1,
        _ => 2,
    });
    keys
}

fn ci(i: &Interval, digits: usize) -> String {
    if i.n > 1 {
        format!("{:.d$} [{:.d$}, {:.d$}]", i.mean, i.low, i.high, d = digits)
    } else {
        format!("{:.d$}", i.mean, d = digits)
    }
}

fn opt_ci(i: &Option<Interval>, digits: usize) -> String {
    i.as_ref().map_or("–".into(), |i| ci(i, digits))
}

fn planners_section(rows: &[stats::PlannerRow]) -> String {
    let mut md = String::from(
        "## Planners side by side\n\nPer domain, all of a planner's configurations together. \
         Success in %, time in wall seconds and cost over solved jobs; brackets: 95 % interval \
         over seeds (deterministic planners run once).\n\n\
         | domain | planner | solved | success % | time s | cost | from population % |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {}/{} | {} | {} | {} | {} |",
            r.group,
            r.planner,
            r.solved,
            r.jobs,
            ci(&r.success, 1),
            opt_ci(&r.seconds, 3),
            opt_ci(&r.cost, 1),
            r.population_share
                .map_or(String::new(), |p| format!("{p:.0}"))
        );
    }
    md.push('\n');
    md
}

fn planners_csv(rows: &[stats::PlannerRow]) -> String {
    let mut csv = String::from("group,planner,jobs,solved,success_mean,success_low,success_high,seconds_mean,seconds_low,seconds_high,cost_mean,cost_low,cost_high,cpu_seconds_mean,cpu_seconds_low,cpu_seconds_high,population_share,actions_mean,effective_space_mean\n");
    let f = |i: &Option<Interval>| {
        i.as_ref().map_or(",,".to_string(), |i| {
            format!("{},{},{}", i.mean, i.low, i.high)
        })
    };
    for r in rows {
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{}",
            r.group,
            r.planner,
            r.jobs,
            r.solved,
            f(&Some(r.success)),
            f(&r.seconds),
            f(&r.cost),
            f(&r.cpu_seconds),
            r.population_share.map_or(String::new(), |p| p.to_string()),
            r.actions.map_or(String::new(), |i| i.mean.to_string()),
            r.effective_space
                .map_or(String::new(), |i| i.mean.to_string())
        );
    }
    csv
}

/// Success and time per planner, domains on the x axis.
fn planners_figure(rows: &[stats::PlannerRow]) -> plots::Figure {
    let mut groups: Vec<String> = rows.iter().map(|r| r.group.clone()).collect();
    groups.dedup();
    let mut names: Vec<String> = rows.iter().map(|r| r.planner.clone()).collect();
    names.sort();
    names.dedup();
    let series = |pick: &dyn Fn(&stats::PlannerRow) -> Option<Interval>| -> Vec<Series> {
        names
            .iter()
            .map(|p| Series {
                group: p.clone(),
                points: rows
                    .iter()
                    .filter(|r| &r.planner == p)
                    .filter_map(|r| pick(r).map(|i| (r.group.clone(), i)))
                    .collect(),
            })
            .collect()
    };
    plots::Figure {
        title: "Planners side by side".into(),
        x_label: "domain".into(),
        categories: groups,
        // One column: the domain names need the width.
        columns: 1,
        panels: vec![
            plots::Panel {
                title: "success (%)".into(),
                y_label: "success (%)".into(),
                series: series(&|r| Some(r.success)),
            },
            plots::Panel {
                title: "time of solved jobs (s)".into(),
                y_label: "time (s)".into(),
                series: series(&|r| r.seconds),
            },
            plots::Panel {
                title: "plan cost of solved jobs".into(),
                y_label: "plan cost".into(),
                series: series(&|r| r.cost),
            },
        ],
    }
}

fn parameter_section(key: &str, per_metric: &[(Metric, Vec<Series>)]) -> String {
    let mut md = format!(
        "## PLAHX against {}\n\nMeans over the domain's instances and the other grid parameters, per seed; \
         brackets: 95 % interval over seeds.\n\n",
        symbol(key)
    );
    for (m, series) in per_metric {
        let mut values: Vec<String> = Vec::new();
        for s in series {
            for (v, _) in &s.points {
                if !values.contains(v) {
                    values.push(v.clone());
                }
            }
        }
        if values.is_empty() {
            continue;
        }
        let _ = writeln!(md, "### {}\n", m.label());
        let _ = writeln!(
            md,
            "| domain | {} |",
            values
                .iter()
                .map(|v| format!("{} = {v}", symbol(key)))
                .collect::<Vec<_>>()
                .join(" | ")
        );
        let _ = writeln!(md, "|---|{}", "---|".repeat(values.len()));
        let digits = match m {
            Metric::Seconds | Metric::Pscr => 3,
            _ => 1,
        };
        for s in series {
            let cells: Vec<String> = values
                .iter()
                .map(|v| {
                    s.points
                        .iter()
                        .find(|(x, _)| x == v)
                        .map_or("–".into(), |(_, i)| ci(i, digits))
                })
                .collect();
            let _ = writeln!(md, "| {} | {} |", s.group, cells.join(" | "));
        }
        md.push('\n');
    }
    md
}

fn parameter_csv(key: &str, per_metric: &[(Metric, Vec<Series>)]) -> String {
    let mut csv = format!("group,{key},metric,mean,low,high,seeds\n");
    for (m, series) in per_metric {
        for s in series {
            for (v, i) in &s.points {
                let _ = writeln!(
                    csv,
                    "{},{v},{},{},{},{},{}",
                    s.group,
                    m.key(),
                    i.mean,
                    i.low,
                    i.high,
                    i.n
                );
            }
        }
    }
    csv
}

fn failures_section(lines: &[ResultLine]) -> String {
    let failed: Vec<&ResultLine> = lines
        .iter()
        .filter(|l| l.status == "error" || l.status == "internal_error")
        .collect();
    if failed.is_empty() {
        return "## Failures\n\nNone.\n".into();
    }
    let mut md = format!("## Failures\n\n{} jobs could not run or failed:\n\n| job | instance | planner | reason |\n|---|---|---|---|\n", failed.len());
    for l in failed.iter().take(50) {
        let reason = l
            .reason
            .as_deref()
            .unwrap_or("")
            .replace('|', "\\|")
            .replace('\n', " ");
        let _ = writeln!(
            md,
            "| {} | {}/{} | {} | {} |",
            l.job, l.group, l.instance, l.planner, reason
        );
    }
    md
}
