//! Plans in the IPC text format that Fast Downward writes and VAL reads:
//!
//! ```text
//! (unstack b a)
//! (put-down b)
//! ; cost = 2 (unit cost)
//! ```
//!
//! Reading is strict where VAL is lax: every non-blank, non-comment line must be one
//! `(name arg …)` (optionally with an `N:` step prefix and a `[duration]` suffix, as temporal
//! planners write); anything else is an error naming the line and column.

use crate::pddl::{Diagnostic, SourceFile, Span};

/// One action line of a plan file, not yet resolved against a domain.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PlanLine {
    /// Lower-cased action name.
    pub name: String,
    /// Lower-cased argument names.
    pub args: Vec<String>,
    /// 1-based line number in the plan file.
    pub line: usize,
    /// Span of the `( … )` in the file.
    pub span: Span,
    /// Spans of the name and each argument.
    pub name_span: Span,
    pub arg_spans: Vec<Span>,
}

/// Writes action names (already `(name arg …)`) as an IPC plan with a unit-cost footer.
///
/// ```
/// let text = plahx_core::plan::format_plan(&["(pick-up a)".to_string(), "(stack a b)".to_string()]);
/// assert_eq!(text, "(pick-up a)\n(stack a b)\n; cost = 2 (unit cost)\n");
/// ```
pub fn format_plan(actions: &[String]) -> String {
    let mut s = String::new();
    for a in actions {
        s.push_str(a);
        s.push('\n');
    }
    s.push_str(&format!("; cost = {} (unit cost)\n", actions.len()));
    s
}

/// Reads every action line of a plan file.
///
/// ```
/// use plahx_core::{pddl::SourceFile, plan::read_plan};
/// let src = SourceFile::new("p.plan", "; found by hand\n(Pick-Up A)\n0: (stack a b) [1]\n");
/// let lines = read_plan(&src).unwrap();
/// assert_eq!(lines[0].name, "pick-up");
/// assert_eq!(lines[1].args, vec!["a", "b"]);
/// let bad = SourceFile::new("bad.plan", "(pick-up a)\npick-up b\n");
/// assert!(read_plan(&bad).unwrap_err().to_string().contains("bad.plan:2:1"));
/// ```
pub fn read_plan(src: &SourceFile) -> Result<Vec<PlanLine>, Diagnostic> {
    let text = src.text();
    let mut out = Vec::new();
    let mut offset = 0;
    for (i, raw) in text.split_inclusive('\n').enumerate() {
        let line_start = offset;
        offset += raw.len();
        let content = raw.split(';').next().unwrap_or("");
        let content = content.trim_end_matches(['\n', '\r']);
        let lead = content.len() - content.trim_start().len();
        let mut body = &content[lead..];
        let mut start = line_start + lead;
        if body.trim().is_empty() {
            continue;
        }
        // Optional `N:` or `N.N:` step prefix.
        if let Some(colon) = body.find(':') {
            let prefix = &body[..colon];
            if !prefix.is_empty()
                && prefix
                    .trim()
                    .chars()
                    .all(|c| c.is_ascii_digit() || c == '.')
                && !prefix.trim().is_empty()
            {
                let rest = &body[colon + 1..];
                let skip = rest.len() - rest.trim_start().len();
                start += colon + 1 + skip;
                body = &rest[skip..];
            }
        }
        let mut body = body.trim_end();
        // Optional `[duration]` suffix.
        if body.ends_with(']') {
            if let Some(open) = body.rfind('[') {
                body = body[..open].trim_end();
            }
        }
        let malformed = |at: usize, msg: &str| {
            src.error(Span::new(at, line_start + content.len()), msg.to_string())
                .with_note("expected one `(action arg …)` per line")
        };
        if !body.starts_with('(') {
            return Err(malformed(
                start,
                "malformed plan line: it does not start with `(`",
            ));
        }
        if !body.ends_with(')') {
            return Err(malformed(
                start,
                "malformed plan line: it does not end with `)`",
            ));
        }
        let inner = &body[1..body.len() - 1];
        if let Some(p) = inner.find(['(', ')']) {
            return Err(malformed(
                start + 1 + p,
                "malformed plan line: nested parentheses",
            ));
        }
        let mut words = Vec::new();
        let mut pos = 0;
        for w in inner.split_whitespace() {
            let at = inner[pos..].find(w).unwrap() + pos;
            pos = at + w.len();
            let s = start + 1 + at;
            if let Some((off, ch)) = w.char_indices().find(|(_, c)| c.is_control()) {
                return Err(malformed(
                    s + off,
                    &format!("malformed plan line: control character U+{:04X}", ch as u32),
                ));
            }
            words.push((w.to_ascii_lowercase(), Span::new(s, s + w.len())));
        }
        if words.is_empty() {
            return Err(malformed(start, "malformed plan line: empty `()`"));
        }
        let (name, name_span) = words.remove(0);
        out.push(PlanLine {
            name,
            args: words.iter().map(|(w, _)| w.clone()).collect(),
            arg_spans: words.iter().map(|(_, s)| *s).collect(),
            line: i + 1,
            span: Span::new(start, start + body.len()),
            name_span,
        });
    }
    Ok(out)
}
