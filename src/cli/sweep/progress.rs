//! What a sweep tells the user while it runs: an indicatif bar with done / failed / running
//! counts and an ETA when stderr is a terminal, one plain line per finished job otherwise
//! (logs of batch jobs, CI).

use super::results::ResultLine;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::Instant;

pub struct Progress {
    bar: Option<ProgressBar>,
    total: usize,
    done: usize,
    failed: usize,
    running: usize,
    started: Instant,
}

impl Progress {
    /// `total` jobs to run now (skipped ones excluded).
    pub fn new(total: usize, quiet: bool) -> Progress {
        let bar = (!quiet && std::io::stderr().is_terminal()).then(|| {
            let b = ProgressBar::with_draw_target(Some(total as u64), ProgressDrawTarget::stderr());
            b.set_style(
                ProgressStyle::with_template(
                    "{elapsed_precise} [{bar:30}] {pos}/{len} {msg} ETA {eta}",
                )
                .expect("the template is valid")
                .progress_chars("=> "),
            );
            b
        });
        Progress {
            bar,
            total,
            done: 0,
            failed: 0,
            running: 0,
            started: Instant::now(),
        }
    }

    pub fn started_job(&mut self) {
        self.running += 1;
        self.redraw();
    }

    /// A job's line was written.
    pub fn finished(&mut self, line: &ResultLine) {
        self.running = self.running.saturating_sub(1);
        if line.status == "solved" {
            self.done += 1;
        } else {
            self.failed += 1;
        }
        match &self.bar {
            Some(b) => {
                b.inc(1);
                self.redraw();
            }
            None => eprintln!(
                "[{}/{}] {:.0}s {} {}/{} {}{}{}: {}{}",
                self.done + self.failed,
                self.total,
                self.started.elapsed().as_secs_f64(),
                line.job,
                line.group,
                line.instance,
                line.planner,
                params_text(line),
                line.seed.map_or(String::new(), |s| format!(" seed={s}")),
                outcome_text(line),
                line.worker
                    .as_deref()
                    .map_or(String::new(), |w| format!(" ({w})")),
            ),
        }
    }

    fn redraw(&self) {
        if let Some(b) = &self.bar {
            b.set_message(format!(
                "done {} failed {} running {}",
                self.done, self.failed, self.running
            ));
        }
    }

    /// Something to say between the bar's redraws.
    pub fn note(&self, text: &str) {
        match &self.bar {
            Some(b) => b.println(text),
            None => eprintln!("{text}"),
        }
    }

    pub fn finish(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }

    pub fn counts(&self) -> (usize, usize) {
        (self.done, self.failed)
    }
}

fn params_text(line: &ResultLine) -> String {
    line.params
        .iter()
        .map(|(k, v)| format!(" {k}={}", v.to_string().trim_matches('"')))
        .collect()
}

fn outcome_text(line: &ResultLine) -> String {
    match (line.status.as_str(), line.length) {
        ("solved", Some(l)) => format!("solved, length {l}, {:.2}s", line.seconds),
        ("error", _) => format!("error: {}", line.reason.as_deref().unwrap_or("")),
        (s, _) => match &line.reason {
            Some(r) => format!("{s} ({r})"),
            None => s.to_string(),
        },
    }
}
