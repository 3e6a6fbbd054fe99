//! Reading untrusted model output: the Z (or PDDL file) inside a completion.
//!
//! Models wrap their answer in prose or Markdown fences. [`region`] keeps the span from the
//! first `(` that opens a wanted form to the end of the last consecutive balanced form and
//! blanks everything else with spaces (newlines kept), so that every diagnostic the checker
//! reports names the line and column *of the completion itself*. Nothing here panics on any
//! input: unbalanced, truncated, binary-looking or huge text all end in a located error.

use plahx_core::pddl::SourceFile;

/// The name diagnostics give the model's output.
pub const COMPLETION: &str = "completion";

/// Where a wanted form can start: `(:` for Z sections, `(define` for PDDL files.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Form {
    /// Z's `(:objects …) (:init …) (:goal …)`.
    Sections,
    /// One `(define …)`.
    Define,
}

/// Byte offset just past the balanced form starting at `start` (an opening parenthesis), or
/// `None` when the text ends first. `;` comments are skipped.
fn form_end(text: &[u8], start: usize) -> Option<usize> {
    let mut depth = 0usize;
    let mut i = start;
    while i < text.len() {
        match text[i] {
            b'(' => depth += 1,
            b')' => {
                depth = depth.checked_sub(1)?;
                if depth == 0 {
                    return Some(i + 1);
                }
            }
            b';' => {
                while i < text.len() && text[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            _ => {}
        }
        i += 1;
    }
    None
}

fn find_ci(haystack: &str, needle: &str, from: usize) -> Option<usize> {
    let h = haystack.as_bytes();
    let n = needle.as_bytes();
    (from..h.len().saturating_sub(n.len() - 1)).find(|&i| h[i..i + n.len()].eq_ignore_ascii_case(n))
}

/// `text` with every byte outside `start..end` blanked (newlines kept), as a located source:
/// a multi-byte character outside becomes as many spaces as it has bytes, so offsets inside
/// stay those of the completion.
fn blank_outside(text: &str, start: usize, end: usize) -> SourceFile {
    let mut out = String::with_capacity(text.len());
    for (i, c) in text.char_indices() {
        if (start..end).contains(&i) || c == '\n' {
            out.push(c);
        } else {
            out.extend(std::iter::repeat_n(' ', c.len_utf8()));
        }
    }
    SourceFile::new(COMPLETION, out)
}

/// The completion with everything outside the wanted forms blanked (same byte offsets).
///
/// ```
/// use plahx_translate::extract::{region, Form};
/// let out = "Sure! Here is Z:\n```\n(:objects a - block)\n(:init (clear a))\n(:goal (holding a))\n```\nDone.";
/// let src = region(out, Form::Sections);
/// assert_eq!(src.text().trim(), "(:objects a - block)\n(:init (clear a))\n(:goal (holding a))");
/// assert_eq!(src.text().len(), out.len());
/// ```
pub fn region(completion: &str, form: Form) -> SourceFile {
    let opener = match form {
        Form::Sections => "(:",
        Form::Define => "(define",
    };
    let Some(start) = find_ci(completion, opener, 0) else {
        return SourceFile::new(COMPLETION, completion.to_string());
    };
    let bytes = completion.as_bytes();
    let mut end;
    let mut at = start;
    loop {
        match form_end(bytes, at) {
            Some(e) => {
                end = e;
                if form == Form::Define {
                    break;
                }
                // Another section follows after whitespace?
                let next = bytes[e..]
                    .iter()
                    .position(|c| !c.is_ascii_whitespace())
                    .map(|p| e + p);
                match next {
                    Some(n) if completion[n..].starts_with(opener) => at = n,
                    _ => break,
                }
            }
            None => {
                // Truncated: keep the rest so the checker reports where it ends.
                end = completion.len();
                break;
            }
        }
    }
    blank_outside(completion, start, end)
}

/// The text of the wanted forms, trimmed (what is stored as "the model's Z").
pub fn region_text(completion: &str, form: Form) -> String {
    region(completion, form).text().trim().to_string()
}

/// Two `(define …)` forms: the domain and the problem (ISR-LLM writes both). The domain is the
/// first form whose head is `(define (domain …`, the problem the first `(define (problem …`.
/// Each is returned as its own located source (blank elsewhere), or `None` when absent.
pub fn domain_and_problem(completion: &str) -> (Option<SourceFile>, Option<SourceFile>) {
    let bytes = completion.as_bytes();
    let mut domain = None;
    let mut problem = None;
    let mut from = 0;
    while let Some(start) = find_ci(completion, "(define", from) {
        let end = form_end(bytes, start).unwrap_or(completion.len());
        let head = completion[start..end.min(start + 200)].to_ascii_lowercase();
        let head: String = head.split_whitespace().collect::<Vec<_>>().join(" ");
        let compact = head.replace("( ", "(");
        if compact.starts_with("(define (domain") && domain.is_none() {
            domain = Some(blank_outside(completion, start, end));
        } else if compact.starts_with("(define (problem") && problem.is_none() {
            problem = Some(blank_outside(completion, start, end));
        }
        if end <= start {
            break;
        }
        from = end;
    }
    (domain, problem)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn truncated_output_keeps_its_tail_for_the_checker() {
        let out = "(:objects a b - block)\n(:init (clear a) (on a";
        let src = region(out, Form::Sections);
        assert_eq!(src.text(), out);
    }

    #[test]
    fn no_form_at_all_is_returned_whole() {
        let src = region("I cannot do that.", Form::Sections);
        assert_eq!(src.text(), "I cannot do that.");
    }

    #[test]
    fn multibyte_prose_keeps_offsets() {
        let out = "Voilà — Z:\n(:objects a - block)\n(:init)\n(:goal (clear a))";
        let src = region(out, Form::Sections);
        assert_eq!(src.text().len(), out.len());
        assert!(src.text().ends_with("(:goal (clear a))"));
    }

    #[test]
    fn unbalanced_closers_do_not_panic() {
        for s in [")))(((", "(:objects ))) (:init", "(:", "(", ""] {
            let _ = region(s, Form::Sections);
            let _ = domain_and_problem(s);
        }
    }

    #[test]
    fn finds_domain_and_problem_in_either_order() {
        let out = "x (define (problem p) (:domain d)) y (define (domain d) (:predicates (p)))";
        let (d, p) = domain_and_problem(out);
        assert!(d.unwrap().text().trim().starts_with("(define (domain d)"));
        assert!(p.unwrap().text().trim().starts_with("(define (problem p)"));
    }
}
