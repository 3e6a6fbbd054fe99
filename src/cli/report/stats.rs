//! The numbers of a report, computed from result lines.
//!
//! Spread over seeds: a metric is first computed per seed (e.g. the success rate over a
//! domain's instances for one seed and one value of N_pop), then [`Interval`] gives the mean
//! of those per-seed values and a 95 % Student-t interval around it. With one seed the
//! interval is the point itself.

use crate::cli::sweep::results::ResultLine;
use std::collections::BTreeMap;

/// A mean over seeds with its 95 % interval.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Interval {
    pub mean: f64,
    pub low: f64,
    pub high: f64,
    /// Seeds the mean is over.
    pub n: usize,
}

impl Interval {
    /// The mean and t-interval of a sample; `None` when empty.
    pub fn of(sample: &[f64]) -> Option<Interval> {
        let n = sample.len();
        if n == 0 {
            return None;
        }
        let mean = sample.iter().sum::<f64>() / n as f64;
        if n == 1 {
            return Some(Interval {
                mean,
                low: mean,
                high: mean,
                n,
            });
        }
        let var = sample.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let half = t975(n - 1) * (var / n as f64).sqrt();
        Some(Interval {
            mean,
            low: mean - half,
            high: mean + half,
            n,
        })
    }
}

/// The 97.5 % quantile of Student's t with `df` degrees of freedom.
fn t975(df: usize) -> f64 {
    const T: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    T.get(df.wrapping_sub(1)).copied().unwrap_or(1.96)
}

/// `metric` per seed over `lines`, then its mean and interval over the seeds; `None` when no
/// seed has a value.
pub fn over_seeds(lines: &[&ResultLine], metric: Metric) -> Option<Interval> {
    let mut per_seed: BTreeMap<Option<u64>, Vec<&ResultLine>> = BTreeMap::new();
    for l in lines {
        per_seed.entry(l.seed).or_default().push(l);
    }
    let sample: Vec<f64> = per_seed
        .values()
        .filter_map(|ls| metric.value(ls))
        .collect();
    Interval::of(&sample)
}

/// What a report plots against a parameter.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Metric {
    /// Solved instances / instances, in percent.
    Success,
    /// Mean wall seconds of solved jobs.
    Seconds,
    /// Mean plan cost of solved jobs.
    Cost,
    /// |Ā^(i)|: distinct actions applied in expanded nodes, mean over local searches.
    EffectiveSpace,
    /// PSCR = |A| / (N_pop · max_j |A^(j)|).
    Pscr,
    /// Solved jobs whose plan came from the population (not the fallback or polishing), in
    /// percent of the solved ones.
    PopulationShare,
    /// Mean CPU seconds of solved jobs (the paper's Table 4; not plotted).
    CpuSeconds,
    /// |A|: ground actions of the task, mean over jobs (the paper's Table 3; not plotted).
    Actions,
}

pub const METRICS: [Metric; 6] = [
    Metric::Success,
    Metric::Seconds,
    Metric::Cost,
    Metric::EffectiveSpace,
    Metric::Pscr,
    Metric::PopulationShare,
];

impl Metric {
    pub fn label(self) -> &'static str {
        match self {
            Metric::Success => "success (%)",
            Metric::Seconds => "time (s)",
            Metric::Cost => "plan cost",
            Metric::EffectiveSpace => "|Ā^(i)|",
            Metric::Pscr => "PSCR",
            Metric::PopulationShare => "population share (%)",
            Metric::CpuSeconds => "CPU time (s)",
            Metric::Actions => "|A|",
        }
    }

    pub fn key(self) -> &'static str {
        match self {
            Metric::Success => "success",
            Metric::Seconds => "seconds",
            Metric::Cost => "cost",
            Metric::EffectiveSpace => "effective_space",
            Metric::Pscr => "pscr",
            Metric::PopulationShare => "population_share",
            Metric::CpuSeconds => "cpu_seconds",
            Metric::Actions => "actions",
        }
    }

    /// The metric over one seed's lines; `None` when it has no value (nothing solved).
    pub fn value(self, lines: &[&ResultLine]) -> Option<f64> {
        let solved: Vec<&&ResultLine> = lines.iter().filter(|l| l.status == "solved").collect();
        let mean = |v: Vec<f64>| (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64);
        match self {
            Metric::Success => {
                (!lines.is_empty()).then(|| 100.0 * solved.len() as f64 / lines.len() as f64)
            }
            Metric::Seconds => mean(solved.iter().map(|l| l.seconds).collect()),
            Metric::Cost => mean(
                solved
                    .iter()
                    .filter_map(|l| l.cost.map(|c| c as f64))
                    .collect(),
            ),
            Metric::EffectiveSpace => mean(
                lines
                    .iter()
                    .filter_map(|l| l.effective_space_mean)
                    .collect(),
            ),
            Metric::Pscr => mean(lines.iter().filter_map(|l| l.pscr).collect()),
            Metric::CpuSeconds => mean(solved.iter().filter_map(|l| l.cpu_seconds).collect()),
            Metric::Actions => mean(
                lines
                    .iter()
                    .filter_map(|l| l.ground_actions.map(|a| a as f64))
                    .collect(),
            ),
            Metric::PopulationShare => (!solved.is_empty()).then(|| {
                let pop = solved
                    .iter()
                    .filter(|l| l.source.as_deref() == Some("population"))
                    .count();
                100.0 * pop as f64 / solved.len() as f64
            }),
        }
    }
}

/// A parameter value as text (`20`, `half`).
pub fn value_text(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// Orders parameter values: numbers by value, then words.
pub fn value_order(a: &serde_json::Value, b: &serde_json::Value) -> std::cmp::Ordering {
    match (a.as_f64(), b.as_f64()) {
        (Some(x), Some(y)) => x.total_cmp(&y),
        (Some(_), None) => std::cmp::Ordering::Less,
        (None, Some(_)) => std::cmp::Ordering::Greater,
        (None, None) => value_text(a).cmp(&value_text(b)),
    }
}

/// One series of a figure: a group's metric at each value of a parameter.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Series {
    pub group: String,
    /// (value, interval) in the parameter's order; values without data are left out.
    pub points: Vec<(String, Interval)>,
}

/// The plahx lines' metric against parameter `key`, per group: the other grid keys are
/// averaged over (marginals, as the paper's figures plot them), then seeds give the interval.
pub fn by_parameter(lines: &[ResultLine], key: &str, metric: Metric) -> (Vec<String>, Vec<Series>) {
    let plahx: Vec<&ResultLine> = lines
        .iter()
        .filter(|l| l.planner == "plahx" && l.params.contains_key(key))
        .collect();
    let mut values: Vec<serde_json::Value> = plahx.iter().map(|l| l.params[key].clone()).collect();
    values.sort_by(value_order);
    values.dedup();
    let labels: Vec<String> = values.iter().map(value_text).collect();
    let mut groups: Vec<String> = plahx.iter().map(|l| l.group.clone()).collect();
    groups.sort();
    groups.dedup();
    let series = groups
        .into_iter()
        .map(|g| {
            let points = values
                .iter()
                .filter_map(|v| {
                    let mine: Vec<&ResultLine> = plahx
                        .iter()
                        .copied()
                        .filter(|l| l.group == g && &l.params[key] == v)
                        .collect();
                    over_seeds(&mine, metric).map(|i| (value_text(v), i))
                })
                .collect();
            Series { group: g, points }
        })
        .collect();
    (labels, series)
}

/// One row of the planners-side-by-side table.
#[derive(Clone, Debug, serde::Serialize)]
pub struct PlannerRow {
    pub group: String,
    pub planner: String,
    pub jobs: usize,
    pub solved: usize,
    pub success: Interval,
    pub seconds: Option<Interval>,
    pub cost: Option<Interval>,
    pub cpu_seconds: Option<Interval>,
    pub population_share: Option<f64>,
    /// |A| and |Ā^(i)| (plahx only): the paper's Table 3.
    pub actions: Option<Interval>,
    pub effective_space: Option<Interval>,
}

/// Every planner on every group, all its configurations together, spread over seeds.
pub fn planners(lines: &[ResultLine]) -> Vec<PlannerRow> {
    let mut keys: Vec<(String, String)> = lines
        .iter()
        .map(|l| (l.group.clone(), l.planner.clone()))
        .collect();
    keys.sort();
    keys.dedup();
    keys.into_iter()
        .map(|(g, p)| {
            let mine: Vec<&ResultLine> = lines
                .iter()
                .filter(|l| l.group == g && l.planner == p)
                .collect();
            let over = |m: Metric| over_seeds(&mine, m);
            let plahx_only = |m: Metric| (p == "plahx").then(|| over(m)).flatten();
            PlannerRow {
                solved: mine.iter().filter(|l| l.status == "solved").count(),
                jobs: mine.len(),
                success: over(Metric::Success).expect("a group has lines"),
                seconds: over(Metric::Seconds),
                cost: over(Metric::Cost),
                cpu_seconds: over(Metric::CpuSeconds),
                actions: plahx_only(Metric::Actions),
                effective_space: plahx_only(Metric::EffectiveSpace),
                population_share: (p == "plahx")
                    .then(|| Metric::PopulationShare.value(&mine))
                    .flatten(),
                group: g,
                planner: p,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_widen_with_spread_and_shrink_to_a_point() {
        let one = Interval::of(&[3.0]).unwrap();
        assert_eq!((one.low, one.high), (3.0, 3.0));
        let i = Interval::of(&[1.0, 2.0, 3.0]).unwrap();
        assert!((i.mean - 2.0).abs() < 1e-12);
        // s = 1, n = 3: half width t(2) / sqrt(3)
        assert!((i.high - i.mean - 4.303 / 3f64.sqrt()).abs() < 1e-9);
        assert!(Interval::of(&[]).is_none());
    }

    #[test]
    fn numbers_sort_before_words() {
        let mut v = [
            serde_json::json!("half"),
            serde_json::json!(11),
            serde_json::json!(5),
        ];
        v.sort_by(value_order);
        assert_eq!(
            v.iter().map(value_text).collect::<Vec<_>>(),
            ["5", "11", "half"]
        );
    }
}
