//! The paper's Tables 3 and 4 from a sweep's planner rows, with the paper's own figures beside
//! ours where the domain is one of its four.
//!
//! Table 3 is |A| and |Ā^(i)| of PLAHX per domain; Table 4 is the CPU seconds of every planner
//! per domain. The paper's numbers come from its machine and its LLM-produced tasks, so the
//! comparison is of shape (which domain is large, which planner is slow), not of values.

use super::opt_ci;
use super::stats::PlannerRow;
use std::fmt::Write as _;

/// One of the paper's four domains: its name in a generated group (`paper/NAME`), and its
/// published |A|, |Ā^(i)| (Table 3) and PLAHX CPU seconds (Table 4).
struct Published {
    domain: &'static str,
    actions: f64,
    effective_space: f64,
    plahx_cpu_seconds: f64,
}

const PUBLISHED: [Published; 4] = [
    Published {
        domain: "blocks",
        actions: 22.6,
        effective_space: 8.27,
        plahx_cpu_seconds: 0.42,
    },
    Published {
        domain: "hanoi",
        actions: 42.36,
        effective_space: 17.73,
        plahx_cpu_seconds: 11.50,
    },
    Published {
        domain: "grippers",
        actions: 17.93,
        effective_space: 10.88,
        plahx_cpu_seconds: 46.29,
    },
    Published {
        domain: "rearrangement",
        actions: 20.89,
        effective_space: 8.54,
        plahx_cpu_seconds: 7.17,
    },
];

fn published(group: &str) -> Option<&'static Published> {
    let name = group.strip_prefix("paper/")?;
    PUBLISHED.iter().find(|p| p.domain == name)
}

/// Both tables as markdown; empty when no row has the numbers (no plahx jobs, no CPU times).
pub fn section(rows: &[PlannerRow]) -> String {
    let mut md = String::new();
    md += &table_3(rows);
    md += &table_4(rows);
    if md.is_empty() {
        return md;
    }
    format!(
        "## The paper's Tables 3–4\n\nOurs: means over the domain's jobs, brackets: 95 % interval \
         over seeds. The paper's: its published figures (its machine, its translated tasks), for \
         the four paper domains.\n\n{md}"
    )
}

fn table_3(rows: &[PlannerRow]) -> String {
    let plahx: Vec<&PlannerRow> = rows
        .iter()
        .filter(|r| r.planner == "plahx" && (r.actions.is_some() || r.effective_space.is_some()))
        .collect();
    if plahx.is_empty() {
        return String::new();
    }
    let mut md = String::from(
        "### Table 3: action space |A| and subspace |Ā^(i)|\n\n\
         | domain | \\|A\\| | \\|Ā^(i)\\| | paper \\|A\\| | paper \\|Ā^(i)\\| |\n|---|---|---|---|---|\n",
    );
    for r in plahx {
        let paper = published(&r.group);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} |",
            r.group,
            opt_ci(&r.actions, 1),
            opt_ci(&r.effective_space, 2),
            paper.map_or("".into(), |p| format!("{:.2}", p.actions)),
            paper.map_or("".into(), |p| format!("{:.2}", p.effective_space)),
        );
    }
    md.push('\n');
    md
}

fn table_4(rows: &[PlannerRow]) -> String {
    let mut planners: Vec<&str> = rows
        .iter()
        .filter(|r| r.cpu_seconds.is_some())
        .map(|r| r.planner.as_str())
        .collect();
    planners.sort();
    planners.dedup();
    if planners.is_empty() {
        return String::new();
    }
    let mut groups: Vec<&str> = rows.iter().map(|r| r.group.as_str()).collect();
    groups.dedup();
    let mut md = format!(
        "### Table 4: CPU time (s) of solved jobs\n\n| domain | {} | paper PLAHX |\n|---|{}---|\n",
        planners.join(" | "),
        "---|".repeat(planners.len())
    );
    for g in groups {
        let cells: Vec<String> = planners
            .iter()
            .map(|p| {
                rows.iter()
                    .find(|r| r.group == g && r.planner == *p)
                    // Paper-size tasks take well under a millisecond.
                    .map_or("".into(), |r| opt_ci(&r.cpu_seconds, 4))
            })
            .collect();
        let paper = published(g).map_or("".into(), |p| format!("{:.2}", p.plahx_cpu_seconds));
        let _ = writeln!(md, "| {g} | {} | {paper} |", cells.join(" | "));
    }
    md.push('\n');
    md
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cli::report::stats::Interval;

    fn row(group: &str, planner: &str, cpu: f64, actions: Option<f64>) -> PlannerRow {
        let point = |v: f64| Interval {
            mean: v,
            low: v,
            high: v,
            n: 1,
        };
        PlannerRow {
            group: group.into(),
            planner: planner.into(),
            jobs: 1,
            solved: 1,
            success: point(100.0),
            seconds: Some(point(cpu)),
            cost: Some(point(4.0)),
            cpu_seconds: Some(point(cpu)),
            population_share: None,
            actions: actions.map(point),
            effective_space: actions.map(|a| point(a / 2.0)),
        }
    }

    #[test]
    fn tables_put_planners_in_columns_and_the_papers_figures_beside_its_domains() {
        let rows = [
            row("ipc/gripper", "astar", 0.5, None),
            row("ipc/gripper", "plahx", 0.25, Some(100.0)),
            row("paper/hanoi", "astar", 0.002, None),
            row("paper/hanoi", "plahx", 0.004, Some(24.0)),
        ];
        let md = section(&rows);
        assert!(
            md.contains("| paper/hanoi | 24.0 | 12.00 | 42.36 | 17.73 |"),
            "{md}"
        );
        assert!(md.contains("| ipc/gripper | 100.0 | 50.00 |  |  |"), "{md}");
        assert!(
            md.contains("| domain | astar | plahx | paper PLAHX |"),
            "{md}"
        );
        assert!(
            md.contains("| paper/hanoi | 0.0020 | 0.0040 | 11.50 |"),
            "{md}"
        );
    }

    #[test]
    fn no_numbers_no_section() {
        let mut r = row("paper/blocks", "astar", 1.0, None);
        r.cpu_seconds = None;
        assert_eq!(section(&[r]), "");
    }
}
