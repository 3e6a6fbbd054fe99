//! Word-level reading of task sentences, shared by the four parsers.
//!
//! The peer data is templated but not uniform: colours and object names the training split
//! never shows, doubled or trailing spaces, upper or lower case at the start of a sentence. So
//! the parsers never compare raw strings: a sentence becomes a [`Phrase`] of lower-cased
//! [`Word`]s, each with the byte span it came from, and is matched against small patterns
//! ([`Phrase::matches`]) whose wildcards capture sub-phrases (a colour, a list of items).
//! Spans index the original [`SourceFile`], so every parse error names file, line and column.

use plahx_core::pddl::{Diagnostic, SourceFile, Span};
use std::cmp::Ordering;

/// A lower-cased word (or a single punctuation character) and where it was written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Word {
    /// The word, lower-cased.
    pub text: String,
    /// Where it was written.
    pub span: Span,
}

/// A run of words: a sentence, a list item, or a part of one.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Phrase {
    /// The words in order.
    pub words: Vec<Word>,
    /// From the first word's start to the last word's end (empty phrases: where they were).
    pub span: Span,
}

fn is_word_char(c: char) -> bool {
    c.is_alphanumeric() || c == '-' || c == '_' || c == '\''
}

/// Splits the text under `span` at any of `seps`, and each part into words. Empty parts are
/// dropped.
///
/// ```
/// use plahx_core::pddl::{SourceFile, Span};
/// use plahx_domains::text::split;
/// let src = SourceFile::new("t", "Room 1 has  Grey key, agent. Room 2 has box. ");
/// let parts = split(&src, Span::new(0, src.text().len()), &['.']);
/// assert_eq!(parts.len(), 2);
/// assert_eq!(parts[0].text(), "room 1 has grey key , agent");
/// assert_eq!(parts[1].span, Span::new(29, 43));
/// ```
pub fn split(src: &SourceFile, span: Span, seps: &[char]) -> Vec<Phrase> {
    let start = span.start as usize;
    let end = (span.end as usize).min(src.text().len());
    let text = &src.text()[start..end];
    let mut out = Vec::new();
    let mut part_start = 0;
    for (i, c) in text.char_indices() {
        if seps.contains(&c) {
            push_part(&mut out, text, start, part_start, i);
            part_start = i + c.len_utf8();
        }
    }
    push_part(&mut out, text, start, part_start, text.len());
    out
}

fn push_part(out: &mut Vec<Phrase>, text: &str, base: usize, from: usize, to: usize) {
    let p = words(&text[from..to], base + from);
    if !p.words.is_empty() {
        out.push(p);
    }
}

/// The words of `text`, whose first byte is at `base` in its file.
pub fn words(text: &str, base: usize) -> Phrase {
    let mut ws = Vec::new();
    let mut cur: Option<usize> = None;
    let mut chars = text.char_indices().peekable();
    while let Some((i, c)) = chars.next() {
        if is_word_char(c) {
            if cur.is_none() {
                cur = Some(i);
            }
            let next_is_word = chars.peek().is_some_and(|&(_, n)| is_word_char(n));
            if !next_is_word {
                let s = cur.take().unwrap_or(i);
                let e = i + c.len_utf8();
                ws.push(Word {
                    text: text[s..e].to_lowercase(),
                    span: Span::new(base + s, base + e),
                });
            }
        } else if !c.is_whitespace() {
            ws.push(Word {
                text: c.to_string(),
                span: Span::new(base + i, base + i + c.len_utf8()),
            });
        }
    }
    let span = match (ws.first(), ws.last()) {
        (Some(a), Some(b)) => a.span.join(b.span),
        _ => Span::new(base, base),
    };
    Phrase { words: ws, span }
}

impl Phrase {
    /// The words joined by single spaces.
    pub fn text(&self) -> String {
        self.words
            .iter()
            .map(|w| w.text.as_str())
            .collect::<Vec<_>>()
            .join(" ")
    }

    /// The sub-phrase of words `from..to`.
    pub fn slice(&self, from: usize, to: usize) -> Phrase {
        let words = self.words[from..to].to_vec();
        let span = match (words.first(), words.last()) {
            (Some(a), Some(b)) => a.span.join(b.span),
            _ => {
                let at = self
                    .words
                    .get(from)
                    .map(|w| w.span.start as usize)
                    .unwrap_or(self.span.end as usize);
                Span::new(at, at)
            }
        };
        Phrase { words, span }
    }

    /// Whether the phrase has no words.
    pub fn is_empty(&self) -> bool {
        self.words.is_empty()
    }

    /// The number of words.
    pub fn len(&self) -> usize {
        self.words.len()
    }

    /// Matches the whole phrase against `pattern`, a space-separated list of literal words and
    /// `*` wildcards (one or more words each); returns what the wildcards captured.
    ///
    /// ```
    /// use plahx_domains::text::words;
    /// let p = words("Light blue disk on top of red disk", 0);
    /// let caps = p.matches("* disk on top of * disk").unwrap();
    /// assert_eq!(caps[0].text(), "light blue");
    /// assert_eq!(caps[1].text(), "red");
    /// assert!(p.matches("* disk in rod *").is_none());
    /// ```
    pub fn matches(&self, pattern: &str) -> Option<Vec<Phrase>> {
        let pat: Vec<&str> = pattern.split_whitespace().collect();
        let mut caps = Vec::new();
        if self.match_from(&pat, 0, &mut caps) {
            Some(caps.into_iter().map(|(a, b)| self.slice(a, b)).collect())
        } else {
            None
        }
    }

    fn match_from(&self, pat: &[&str], at: usize, caps: &mut Vec<(usize, usize)>) -> bool {
        let Some((&p, rest)) = pat.split_first() else {
            return at == self.words.len();
        };
        if p == "*" {
            for end in at + 1..=self.words.len() {
                caps.push((at, end));
                if self.match_from(rest, end, caps) {
                    return true;
                }
                caps.pop();
            }
            false
        } else {
            at < self.words.len() && self.words[at].text == p && self.match_from(rest, at + 1, caps)
        }
    }

    /// Splits at the literal word `sep` (for example `,` or `and`), dropping empty parts.
    pub fn split_at_words(&self, seps: &[&str]) -> Vec<Phrase> {
        let mut out = Vec::new();
        let mut from = 0;
        for (i, w) in self.words.iter().enumerate() {
            if seps.contains(&w.text.as_str()) {
                if i > from {
                    out.push(self.slice(from, i));
                }
                from = i + 1;
            }
        }
        if from < self.words.len() {
            out.push(self.slice(from, self.words.len()));
        }
        out
    }

    /// The phrase without a leading `a`, `an` or `the`.
    pub fn without_article(&self) -> Phrase {
        match self.words.first().map(|w| w.text.as_str()) {
            Some("a" | "an" | "the") if self.words.len() > 1 => self.slice(1, self.words.len()),
            _ => self.clone(),
        }
    }

    /// The phrase as one number, or an error at it.
    pub fn number(&self, src: &SourceFile, what: &str) -> Result<u32, Diagnostic> {
        match self.words.as_slice() {
            [w] => w.text.parse::<u32>().map_err(|_| {
                src.error(
                    w.span,
                    format!("expected the number of the {what}, found `{}`", w.text),
                )
            }),
            _ => Err(src.error(
                self.span,
                format!("expected the number of the {what}, found `{}`", self.text()),
            )),
        }
    }
}

/// A name usable as a PDDL object: lower case, letters, digits and `-` only, starting with a
/// letter, never a PDDL keyword.
///
/// ```
/// use plahx_domains::text::pddl_name;
/// assert_eq!(pddl_name("Light Blue"), "light-blue");
/// assert_eq!(pddl_name("3rd"), "x-3rd");
/// assert_eq!(pddl_name("and"), "and-x");
/// ```
pub fn pddl_name(s: &str) -> String {
    let mut out = String::new();
    for c in s.to_lowercase().chars() {
        if c.is_ascii_alphanumeric() {
            out.push(c);
        } else if !out.ends_with('-') && !out.is_empty() {
            out.push('-');
        }
    }
    while out.ends_with('-') {
        out.pop();
    }
    if !out.starts_with(|c: char| c.is_ascii_alphabetic()) {
        out = format!("x-{out}");
    }
    const KEYWORDS: [&str; 14] = [
        "and", "or", "not", "imply", "either", "object", "forall", "exists", "when", "define",
        "domain", "problem", "increase", "decrease",
    ];
    if KEYWORDS.contains(&out.as_str()) {
        out.push_str("-x");
    }
    out
}

/// Compares names so that `room2 < room10` (runs of digits compare as numbers).
///
/// ```
/// use plahx_domains::text::natural_cmp;
/// let mut v = vec!["b10", "b2", "a"];
/// v.sort_by(|a, b| natural_cmp(a, b));
/// assert_eq!(v, ["a", "b2", "b10"]);
/// ```
pub fn natural_cmp(a: &str, b: &str) -> Ordering {
    fn chunks(s: &str) -> Vec<(bool, &str)> {
        let mut out = Vec::new();
        let mut start = 0;
        let bytes = s.as_bytes();
        for i in 1..=bytes.len() {
            if i == bytes.len() || bytes[i].is_ascii_digit() != bytes[start].is_ascii_digit() {
                out.push((bytes[start].is_ascii_digit(), &s[start..i]));
                start = i;
            }
        }
        out
    }
    let (ca, cb) = (chunks(a), chunks(b));
    for (x, y) in ca.iter().zip(&cb) {
        let o = match (x, y) {
            ((true, p), (true, q)) => {
                let (p, q) = (p.trim_start_matches('0'), q.trim_start_matches('0'));
                p.len().cmp(&q.len()).then(p.cmp(q))
            }
            ((_, p), (_, q)) => p.cmp(q),
        };
        if o != Ordering::Equal {
            return o;
        }
    }
    ca.len().cmp(&cb.len()).then(a.cmp(b))
}

/// `word` with its first letter in upper case.
///
/// ```
/// assert_eq!(plahx_domains::text::capitalize("gray disk"), "Gray disk");
/// ```
pub fn capitalize(word: &str) -> String {
    let mut c = word.chars();
    match c.next() {
        Some(f) => f.to_uppercase().collect::<String>() + c.as_str(),
        None => String::new(),
    }
}

/// Colour tables of the sources the paper's language comes from.
pub mod colours {
    /// BabyAI's six colours (Grippers).
    pub const BABYAI: [&str; 6] = ["red", "green", "blue", "purple", "yellow", "grey"];
    /// The Ravens colours of the SayCanPay Hanoi and put-block-in-bowl episodes, with the two
    /// further Ravens colours the episodes do not use (Hanoi, Rearrangement).
    pub const RAVENS: [&str; 11] = [
        "blue", "red", "green", "orange", "yellow", "purple", "pink", "cyan", "brown", "gray",
        "white",
    ];
    /// RLBench/GemBench's twenty colours, where the paper's "rose" comes from (Blocks).
    pub const RLBENCH: [&str; 20] = [
        "red", "maroon", "lime", "green", "blue", "navy", "yellow", "cyan", "magenta", "silver",
        "gray", "orange", "olive", "purple", "teal", "azure", "violet", "rose", "black", "white",
    ];
}

/// Sorts literals into a canonical order: by predicate as listed in `order` (others last),
/// then by arguments in natural order, so Z texts of equal tasks are equal.
///
/// ```
/// use plahx_core::abstraction::Literal;
/// let mut v = vec![Literal::atom("clear", &["b10"]), Literal::atom("on", &["b2", "b1"]), Literal::atom("clear", &["b9"])];
/// plahx_domains::text::sort_literals(&mut v, &["on", "clear"]);
/// let names: Vec<String> = v.iter().map(|l| l.to_string()).collect();
/// assert_eq!(names, ["(on b2 b1)", "(clear b9)", "(clear b10)"]);
/// ```
pub fn sort_literals(v: &mut [plahx_core::abstraction::Literal], order: &[&str]) {
    let rank = |p: &str| order.iter().position(|x| *x == p).unwrap_or(order.len());
    v.sort_by(|a, b| {
        rank(&a.predicate).cmp(&rank(&b.predicate)).then_with(|| {
            a.args
                .iter()
                .zip(&b.args)
                .map(|(x, y)| natural_cmp(x, y))
                .find(|o| o.is_ne())
                .unwrap_or(std::cmp::Ordering::Equal)
        })
    });
}
