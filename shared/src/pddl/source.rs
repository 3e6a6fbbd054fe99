//! Source text with byte spans and the diagnostics that point into it.
//!
//! Every error the front end reports names the file, the 1-based line and column, and shows the
//! offending line with a caret underline, in the style of rustc and aries:
//!
//! ```text
//! error: unknown predicate `onn`
//!   --> blocks.pddl:12:18
//!    |
//! 12 |   :precondition (onn ?x ?y)
//!    |                  ^^^
//! ```
//!
//! A [`Diagnostic`] renders its location when it is created, so it stays meaningful after the
//! [`SourceFile`] is gone (it is sent between threads and processes, and printed much later).

use serde::{Deserialize, Serialize};
use std::fmt;

/// A half-open byte range `[start, end)` into one [`SourceFile`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Span {
    pub start: u32,
    pub end: u32,
}

impl Span {
    /// A span covering `start..end`.
    ///
    /// ```
    /// let s = plahx_core::pddl::Span::new(3, 7);
    /// assert_eq!((s.start, s.end), (3, 7));
    /// ```
    pub fn new(start: usize, end: usize) -> Span {
        Span {
            start: start as u32,
            end: end.max(start) as u32,
        }
    }

    /// The smallest span covering both.
    pub fn join(self, other: Span) -> Span {
        Span {
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }
}

/// A named text (a PDDL file, a plan file, a string given on the command line).
#[derive(Clone, Debug)]
pub struct SourceFile {
    name: String,
    text: String,
    line_starts: Vec<usize>,
}

impl SourceFile {
    /// Wraps already-decoded text.
    ///
    /// ```
    /// let src = plahx_core::pddl::SourceFile::new("t.pddl", "(a\n b)");
    /// assert_eq!(src.line_col(4), (2, 2));
    /// ```
    pub fn new(name: impl Into<String>, text: impl Into<String>) -> SourceFile {
        let text = text.into();
        let mut line_starts = vec![0];
        line_starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        SourceFile {
            name: name.into(),
            text,
            line_starts,
        }
    }

    /// Decodes raw bytes, refusing binary input with a diagnostic at the first bad byte.
    ///
    /// ```
    /// use plahx_core::pddl::SourceFile;
    /// assert!(SourceFile::from_bytes("ok.pddl", b"(define)".to_vec()).is_ok());
    /// let err = SourceFile::from_bytes("bin.pddl", vec![b'(', 0xff, b')']).unwrap_err();
    /// assert!(err.to_string().contains("bin.pddl:1:2"));
    /// ```
    pub fn from_bytes(name: impl Into<String>, bytes: Vec<u8>) -> Result<SourceFile, Diagnostic> {
        let name = name.into();
        match String::from_utf8(bytes) {
            Ok(text) => Ok(SourceFile::new(name, text)),
            Err(e) => {
                let valid = e.utf8_error().valid_up_to();
                let bytes = e.into_bytes();
                let prefix = String::from_utf8_lossy(&bytes[..valid]).into_owned();
                let src = SourceFile::new(name, prefix);
                Err(src.error(
                    Span::new(valid, valid),
                    "the file is not UTF-8 text (binary input?)",
                ))
            }
        }
    }

    /// Reads a file from disk; I/O failures become diagnostics naming the path.
    pub fn read(path: impl AsRef<std::path::Path>) -> Result<SourceFile, Diagnostic> {
        let path = path.as_ref();
        let name = path.display().to_string();
        match std::fs::read(path) {
            Ok(bytes) => SourceFile::from_bytes(name, bytes),
            Err(e) => Err(Diagnostic::plain(format!("cannot read {name}: {e}"))),
        }
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn text(&self) -> &str {
        &self.text
    }

    /// The 1-based line and column (in characters) of a byte offset.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let line = match self.line_starts.binary_search(&offset) {
            Ok(i) => i,
            Err(i) => i - 1,
        };
        let start = self.line_starts[line];
        let col = self.text[start..offset].chars().count() + 1;
        (line + 1, col)
    }

    fn line_text(&self, line: usize) -> &str {
        let start = self.line_starts[line - 1];
        let end = self
            .line_starts
            .get(line)
            .map(|&e| e - 1)
            .unwrap_or(self.text.len());
        self.text[start..end].trim_end_matches('\r')
    }

    /// An error diagnostic at `span`.
    pub fn error(&self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.diagnostic(Severity::Error, span, message)
    }

    /// A warning diagnostic at `span`.
    pub fn warning(&self, span: Span, message: impl Into<String>) -> Diagnostic {
        self.diagnostic(Severity::Warning, span, message)
    }

    fn diagnostic(&self, severity: Severity, span: Span, message: impl Into<String>) -> Diagnostic {
        let (line, column) = self.line_col(span.start as usize);
        let text = self.line_text(line);
        // The underline stays on the first line of a multi-line span.
        let line_end_col = text.chars().count() + 1;
        let (_, end_col) = self.line_col(span.end as usize);
        let end_line = self.line_col(span.end as usize).0;
        let width = if end_line == line && end_col > column {
            end_col - column
        } else {
            (line_end_col.saturating_sub(column)).max(1)
        };
        let shown: String = text
            .chars()
            .map(|c| if c == '\t' { ' ' } else { c })
            .collect();
        Diagnostic {
            severity,
            message: message.into(),
            location: Some(Box::new(Location {
                file: self.name.clone(),
                line,
                column,
                line_text: shown,
                width: width.min(200),
            })),
            notes: Vec::new(),
        }
    }
}

/// Whether a diagnostic stops the work or only informs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Severity {
    Error,
    Warning,
}

/// Where a diagnostic points: file, 1-based line and column, and the line itself.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Location {
    pub file: String,
    pub line: usize,
    pub column: usize,
    pub line_text: String,
    pub width: usize,
}

/// An error or warning with its location already rendered.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Diagnostic {
    pub severity: Severity,
    pub message: String,
    /// Boxed: diagnostics travel in `Result`s, which stay small this way.
    pub location: Option<Box<Location>>,
    pub notes: Vec<String>,
}

impl Diagnostic {
    /// An error without a source location (for example, a file that cannot be opened).
    pub fn plain(message: impl Into<String>) -> Diagnostic {
        Diagnostic {
            severity: Severity::Error,
            message: message.into(),
            location: None,
            notes: Vec::new(),
        }
    }

    /// Adds a `= note:` line.
    pub fn with_note(mut self, note: impl Into<String>) -> Diagnostic {
        self.notes.push(note.into());
        self
    }

    /// `file:line:col`, or an empty string when the diagnostic has no location.
    pub fn position(&self) -> String {
        match &self.location {
            Some(l) => format!("{}:{}:{}", l.file, l.line, l.column),
            None => String::new(),
        }
    }
}

impl fmt::Display for Diagnostic {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let kind = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        writeln!(f, "{kind}: {}", self.message)?;
        if let Some(l) = &self.location {
            let num = l.line.to_string();
            let pad = " ".repeat(num.len());
            writeln!(f, "{pad}--> {}:{}:{}", l.file, l.line, l.column)?;
            writeln!(f, "{pad} |")?;
            writeln!(f, "{num} | {}", l.line_text)?;
            write!(
                f,
                "{pad} | {}{}",
                " ".repeat(l.column - 1),
                "^".repeat(l.width.max(1))
            )?;
        }
        for n in &self.notes {
            write!(f, "\n  = note: {n}")?;
        }
        Ok(())
    }
}

impl std::error::Error for Diagnostic {}
