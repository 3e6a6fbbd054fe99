//! Reading text into s-expressions: the only layer that sees characters.
//!
//! The reader is iterative (an explicit stack, never recursion) and caps nesting at
//! [`MAX_DEPTH`], so hostile input cannot overflow the stack of this or of any later pass that
//! walks the tree recursively. Symbols are lower-cased here because PDDL names are
//! case-insensitive; every later pass compares plain strings.

use super::source::{Diagnostic, SourceFile, Span};

/// Deepest list nesting accepted. Real PDDL stays below 15.
pub const MAX_DEPTH: usize = 128;

/// A node of the tree: a list `( … )` or an atom (a name, `?variable`, `:keyword` or number).
#[derive(Clone, Debug, PartialEq)]
pub enum SExpr {
    List(Vec<SExpr>, Span),
    Atom(String, Span),
}

impl SExpr {
    pub fn span(&self) -> Span {
        match self {
            SExpr::List(_, s) | SExpr::Atom(_, s) => *s,
        }
    }

    /// The atom's text, if this is an atom.
    pub fn as_atom(&self) -> Option<&str> {
        match self {
            SExpr::Atom(t, _) => Some(t),
            SExpr::List(..) => None,
        }
    }

    /// The items, if this is a list.
    pub fn as_list(&self) -> Option<&[SExpr]> {
        match self {
            SExpr::List(items, _) => Some(items),
            SExpr::Atom(..) => None,
        }
    }

    /// The head atom of a list, such as `and` in `(and …)`.
    pub fn head(&self) -> Option<&str> {
        self.as_list()?.first()?.as_atom()
    }
}

/// Reads every top-level expression of `src`.
///
/// ```
/// use plahx_core::pddl::{sexpr::{read, SExpr}, SourceFile};
/// let src = SourceFile::new("x", "(Define (A ?x)) ; comment");
/// let top = read(&src).unwrap();
/// assert_eq!(top.len(), 1);
/// assert_eq!(top[0].head(), Some("define"));
/// ```
pub fn read(src: &SourceFile) -> Result<Vec<SExpr>, Diagnostic> {
    let text = src.text();
    let bytes = text.as_bytes();
    // Each open list: its items so far and the offset of its `(`.
    let mut stack: Vec<(Vec<SExpr>, usize)> = Vec::new();
    let mut top: Vec<SExpr> = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        let b = bytes[i];
        match b {
            b' ' | b'\t' | b'\n' | b'\r' | 0x0c => i += 1,
            b';' => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
            }
            b'(' => {
                if stack.len() >= MAX_DEPTH {
                    return Err(src.error(
                        Span::new(i, i + 1),
                        format!("lists nested deeper than {MAX_DEPTH} levels"),
                    ));
                }
                stack.push((Vec::new(), i));
                i += 1;
            }
            b')' => {
                let Some((items, open)) = stack.pop() else {
                    return Err(src.error(Span::new(i, i + 1), "unexpected `)` with no open `(`"));
                };
                let node = SExpr::List(items, Span::new(open, i + 1));
                match stack.last_mut() {
                    Some((parent, _)) => parent.push(node),
                    None => top.push(node),
                }
                i += 1;
            }
            _ => {
                let start = i;
                while i < bytes.len() {
                    let c = bytes[i];
                    if matches!(c, b' ' | b'\t' | b'\n' | b'\r' | 0x0c | b'(' | b')' | b';') {
                        break;
                    }
                    i += 1;
                }
                let word = &text[start..i];
                if let Some((off, ch)) = word.char_indices().find(|(_, c)| c.is_control()) {
                    return Err(src.error(
                        Span::new(start + off, start + off + ch.len_utf8()),
                        format!("unexpected control character U+{:04X}", ch as u32),
                    ));
                }
                let atom = SExpr::Atom(word.to_ascii_lowercase(), Span::new(start, i));
                match stack.last_mut() {
                    Some((parent, _)) => parent.push(atom),
                    None => top.push(atom),
                }
            }
        }
    }
    if let Some((_, open)) = stack.last() {
        return Err(src.error(
            Span::new(*open, *open + 1),
            "this `(` is never closed (unexpected end of file)",
        ));
    }
    Ok(top)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deep_nesting_is_an_error_not_a_crash() {
        let text = "(".repeat(100_000) + &")".repeat(100_000);
        let src = SourceFile::new("deep.pddl", text);
        let err = read(&src).unwrap_err();
        assert!(err.message.contains("nested deeper"), "{err}");
    }

    #[test]
    fn unbalanced_parentheses_name_the_position() {
        let src = SourceFile::new("u.pddl", "(define\n  (domain x)");
        let err = read(&src).unwrap_err();
        assert_eq!(err.position(), "u.pddl:1:1");
        let src = SourceFile::new("v.pddl", "(a))");
        assert_eq!(read(&src).unwrap_err().position(), "v.pddl:1:4");
    }

    #[test]
    fn control_characters_are_refused() {
        let src = SourceFile::new("c.pddl", "(a b\u{1}c)");
        assert!(read(&src)
            .unwrap_err()
            .message
            .contains("control character"));
    }
}
