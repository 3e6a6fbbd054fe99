//! The reader of SayCanPay oracle-plan files: episodes of tagged lines.
//!
//! ```text
//! [Seed] 2
//! [Goal] pick up the box.
//! [Initial State] Room 1 has blue ball, agent, grey key. …
//! [Step 1] pick up blue ball
//! [Observation] picked blue ball
//! …
//! [Step 7] done picking up
//! ```
//!
//! Episodes are separated by blank lines (or start at a `[Seed]` or `[Goal]` line that follows
//! another episode's content). Tags are matched case-insensitively with any spacing. The step
//! whose text starts with "done" ends the episode ([`Episode::done`]); it is an action only
//! where the domain says so (Grippers with a goal that accepts any of several items). Nothing
//! is skipped:
//! whatever the reader cannot place (a line without a tag, a second `[Goal]`, a step numbered
//! out of order, a step after "done") becomes a problem of its episode, with file, line and
//! column, and the importer reports the episode as failed.

use plahx_core::pddl::{Diagnostic, SourceFile, Span};

/// One `[Step i]` line and its `[Observation]`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Step {
    /// The `i` of `[Step i]`.
    pub number: u32,
    /// The step's text (after the tag, trimmed).
    pub text: Span,
    /// The text of the `[Observation]` that follows it.
    pub observation: Option<Span>,
}

/// One episode.
#[derive(Clone, Debug)]
pub struct Episode {
    /// 1-based position in the file.
    pub index: usize,
    /// The `[Seed]` value as written.
    pub seed: Option<String>,
    /// A file-unique identifier: `seed-N` (`seed-N-2` for a repeated seed), or `episode-K`.
    pub id: String,
    /// 1-based line of the episode's first line.
    pub line: usize,
    /// Span of that first line (for errors about the whole episode).
    pub head: Span,
    /// The text after `[Goal]`.
    pub goal: Option<Span>,
    /// The text after `[Initial State]`.
    pub init: Option<Span>,
    /// The oracle's steps, without the terminator.
    pub steps: Vec<Step>,
    /// The terminating "done …" step, if present.
    pub done: Option<Span>,
    /// What the reader could not place.
    pub problems: Vec<Diagnostic>,
}

impl Episode {
    fn new(index: usize, line: usize, head: Span) -> Episode {
        Episode {
            index,
            seed: None,
            id: String::new(),
            line,
            head,
            goal: None,
            init: None,
            steps: Vec::new(),
            done: None,
            problems: Vec::new(),
        }
    }

    fn has_content(&self) -> bool {
        self.seed.is_some()
            || self.goal.is_some()
            || self.init.is_some()
            || !self.steps.is_empty()
            || self.done.is_some()
            || !self.problems.is_empty()
    }
}

/// Trims a span of `text` to its non-blank part.
fn trim(text: &str, start: usize, end: usize) -> Span {
    let s = &text[start..end];
    let lead = s.len() - s.trim_start().len();
    let t = s.trim();
    Span::new(start + lead, start + lead + t.len())
}

/// Reads every episode of a file.
///
/// ```
/// use plahx_core::pddl::SourceFile;
/// use plahx_domains::saycanpay::read_episodes;
/// let src = SourceFile::new("f.txt", "[Seed] 3\n[Goal] g.\n[Initial State] s. \n[Step 1] put a\n\
///     [Observation] ok\n[Step 2] done putting\n\n[seed]  4\n[Goal] g2.\nstray line\n");
/// let eps = read_episodes(&src);
/// assert_eq!(eps.len(), 2);
/// assert_eq!(eps[0].id, "seed-3");
/// assert_eq!(src.text()[eps[0].steps[0].text.start as usize..eps[0].steps[0].text.end as usize].to_string(), "put a");
/// assert!(eps[0].done.is_some() && eps[0].problems.is_empty());
/// assert_eq!(eps[1].problems[0].position(), "f.txt:10:1");
/// ```
pub fn read_episodes(src: &SourceFile) -> Vec<Episode> {
    let text = src.text();
    let mut out: Vec<Episode> = Vec::new();
    let mut cur: Option<Episode> = None;
    let mut offset = 0;
    let finish = |cur: &mut Option<Episode>, out: &mut Vec<Episode>| {
        if let Some(e) = cur.take() {
            if e.has_content() {
                out.push(e);
            }
        }
    };
    for (i, raw) in text.split_inclusive('\n').enumerate() {
        let line_no = i + 1;
        let start = offset;
        offset += raw.len();
        let body_end = start + raw.trim_end_matches(['\n', '\r']).len();
        let span = trim(text, start, body_end);
        let line = &text[span.start as usize..span.end as usize];
        if line.is_empty() {
            finish(&mut cur, &mut out);
            continue;
        }
        let tag = if line.starts_with('[') {
            line.find(']').map(|close| {
                let name = line[1..close]
                    .split_whitespace()
                    .collect::<Vec<_>>()
                    .join(" ")
                    .to_lowercase();
                let rest = trim(text, span.start as usize + close + 1, span.end as usize);
                (name, rest)
            })
        } else {
            None
        };
        // A [Seed] or [Goal] after content starts a new episode.
        if let Some((name, _)) = &tag {
            let starts_new = match name.as_str() {
                "seed" => cur.as_ref().is_some_and(|e| e.has_content()),
                "goal" => cur.as_ref().is_some_and(|e| e.goal.is_some()),
                _ => false,
            };
            if starts_new {
                finish(&mut cur, &mut out);
            }
        }
        let ep = cur.get_or_insert_with(|| Episode::new(out.len() + 1, line_no, span));
        let value = |s: Span| text[s.start as usize..s.end as usize].to_string();
        match tag {
            None => ep.problems.push(src.error(
                span,
                "a line without a tag: expected `[Seed]`, `[Goal]`, `[Initial State]`, `[Step i]` or `[Observation]`",
            )),
            Some((name, rest)) => match name.as_str() {
                "seed" => ep.seed = Some(value(rest)),
                "goal" => ep.goal = Some(rest),
                "initial state" => {
                    if ep.init.is_some() {
                        ep.problems.push(src.error(span, "a second `[Initial State]` in one episode"));
                    }
                    ep.init = Some(rest);
                }
                "observation" => match ep.steps.last_mut() {
                    Some(s) if ep.done.is_none() => s.observation = Some(rest),
                    _ if ep.done.is_some() => {}
                    _ => ep.problems.push(src.error(span, "an `[Observation]` before any step")),
                },
                n if n.starts_with("step") => {
                    let num = n["step".len()..].trim();
                    let expected = ep.steps.len() + 1 + usize::from(ep.done.is_some());
                    match num.parse::<u32>() {
                        Ok(k) if k as usize == expected => {}
                        Ok(k) => ep.problems.push(src.error(span, format!("step {k} where step {expected} was expected"))),
                        Err(_) => ep.problems.push(src.error(span, format!("`[{n}]`: expected `[Step N]` with a number"))),
                    }
                    let number = num.parse::<u32>().unwrap_or(expected as u32);
                    let words = value(rest).to_lowercase();
                    if ep.done.is_some() {
                        ep.problems.push(src.error(span, "a step after the episode's `done` step"));
                    } else if words.split_whitespace().next() == Some("done") {
                        ep.done = Some(rest);
                    } else if rest.start == rest.end {
                        ep.problems.push(src.error(span, "an empty step"));
                    } else {
                        ep.steps.push(Step {
                            number,
                            text: rest,
                            observation: None,
                        });
                    }
                }
                other => ep.problems.push(src.error(span, format!("unknown tag `[{other}]`"))),
            },
        }
    }
    finish(&mut cur, &mut out);
    // Identifiers, and the problems of episodes missing a part.
    let mut seen: Vec<String> = Vec::new();
    for e in &mut out {
        let base = match &e.seed {
            Some(s) if !s.is_empty() => format!(
                "seed-{}",
                crate::text::pddl_name(s).trim_start_matches("x-")
            ),
            _ => format!("episode-{}", e.index),
        };
        let k = seen.iter().filter(|s| **s == base).count();
        e.id = if k == 0 {
            base.clone()
        } else {
            format!("{base}-{}", k + 1)
        };
        seen.push(base);
        if e.goal.is_none() {
            e.problems
                .push(src.error(e.head, "the episode has no `[Goal]`"));
        }
        if e.init.is_none() {
            e.problems
                .push(src.error(e.head, "the episode has no `[Initial State]`"));
        }
    }
    out
}
