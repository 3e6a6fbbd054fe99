//! Grammar-constrained decoding: a GBNF grammar of Z generated from the domain.
//!
//! The grammar fixes Z's layout (three sections in order), lets atoms use only the domain's
//! predicates with exactly their arities, lets `(:objects …)` use only the domain's types, and —
//! where the domain's demonstrations show that object names are spelled from the task's own
//! words ([`names_follow_text`]) — lets names be only identifiers that the task text yields
//! ([`text_identifiers`]). Decoding under it cannot produce a syntax error of the Z layout, an
//! unknown predicate or a wrong arity; the checker still catches what a context-free grammar
//! cannot express (an atom naming an object the `(:objects …)` line did not declare, a type
//! mismatch), and a model can still run into the token cap inside an endless list.
//!
//! llama.cpp's sampler (embedded) and llama-server's `grammar` request field take this text.

use crate::demos::Demonstration;
use plahx_core::pddl::DomainModel;
use std::collections::BTreeSet;
use std::fmt::Write;

fn literal(s: &str) -> String {
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            '\n' => out.push_str("\\n"),
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

/// The words of a text as identifiers (lower-cased runs of letters, digits, `-`, `_`), and the
/// joins of two and three consecutive words with `-` and without a separator: "gray disk" →
/// `gray-disk`, "rod 3" → `rod3`, "red block 1" → `red-block-1`.
///
/// ```
/// let ids = plahx_translate::grammar::text_identifiers("Move the gray disk to rod 3.");
/// assert!(ids.contains("gray-disk") && ids.contains("rod3") && ids.contains("move"));
/// ```
pub fn text_identifiers(text: &str) -> BTreeSet<String> {
    let words: Vec<String> = text
        .split(|c: char| !(c.is_alphanumeric() || c == '-' || c == '_'))
        .filter(|w| !w.is_empty())
        .map(|w| w.to_lowercase())
        .filter(|w| w.chars().next().is_some_and(|c| c.is_ascii_alphanumeric()))
        .collect();
    let mut out = BTreeSet::new();
    for i in 0..words.len() {
        out.insert(words[i].clone());
        for n in 2..=3 {
            if i + n <= words.len() {
                let part = &words[i..i + n];
                out.insert(part.join("-"));
                out.insert(part.concat());
            }
        }
    }
    out.retain(|w| w.starts_with(|c: char| c.is_ascii_alphabetic()));
    out
}

/// Whether every object name of every demonstration is among its own text's identifiers: then
/// the domain spells names from the task's words and the grammar may restrict them.
pub fn names_follow_text(shots: &[Demonstration]) -> bool {
    !shots.is_empty()
        && shots.iter().all(|d| {
            let ids = text_identifiers(&d.text);
            object_names(&d.z).iter().all(|n| ids.contains(n))
        })
}

/// The declared object names of a Z text (the words before each `- type` in `(:objects …)`).
fn object_names(z: &str) -> Vec<String> {
    let Some(start) = z.find("(:objects") else {
        return Vec::new();
    };
    let rest = &z[start + "(:objects".len()..];
    let body = &rest[..rest.find(')').unwrap_or(rest.len())];
    let mut names = Vec::new();
    let mut after_dash = false;
    for w in body.split_whitespace() {
        if w == "-" {
            after_dash = true;
        } else if after_dash {
            after_dash = false;
        } else {
            names.push(w.to_lowercase());
        }
    }
    names
}

/// The GBNF grammar of Z for `model`; `names`, when given, are the only object names allowed
/// (the domain's constants are always allowed).
///
/// ```
/// let d = plahx_domains::Domain::Blocks.model();
/// let g = plahx_translate::grammar::abstraction_grammar(d, Some(&["b1".to_string()]));
/// assert!(g.starts_with("root ::= objects \"\\n\" init \"\\n\" goal"));
/// assert!(g.contains("\"(on\" \" \" name \" \" name \")\""));
/// assert!(g.contains("name ::= \"b1\""));
/// ```
pub fn abstraction_grammar(model: &DomainModel, names: Option<&[String]>) -> String {
    let mut g = String::new();
    let _ = writeln!(g, "root ::= objects \"\\n\" init \"\\n\" goal");
    let _ = writeln!(
        g,
        "objects ::= \"(:objects\" group+ \")\"\ngroup ::= (\" \" name)+ \" - \" type"
    );
    let _ = writeln!(g, "init ::= \"(:init\" (\" \" atom)* \")\"");
    let negative = model
        .requirements
        .iter()
        .any(|r| r == ":negative-preconditions");
    if negative {
        let _ = writeln!(g, "goal ::= \"(:goal\" (\" \" literal)+ \")\"");
        let _ = writeln!(g, "literal ::= atom | \"(not \" atom \")\"");
    } else {
        let _ = writeln!(g, "goal ::= \"(:goal\" (\" \" atom)+ \")\"");
    }
    let atoms: Vec<String> = model
        .predicates
        .iter()
        .map(|p| {
            let mut alt = literal(&format!("({}", p.name));
            for _ in &p.params {
                alt.push_str(" \" \" name");
            }
            alt.push_str(" \")\"");
            alt
        })
        .collect();
    let _ = writeln!(g, "atom ::= {}", atoms.join(" | "));
    let types: Vec<String> = model
        .types
        .iter()
        .filter(|t| t.name != "object" || model.types.len() == 1)
        .map(|t| literal(&t.name))
        .collect();
    let _ = writeln!(g, "type ::= {}", types.join(" | "));
    let mut allowed: BTreeSet<String> = BTreeSet::new();
    if let Some(ns) = names {
        allowed.extend(ns.iter().cloned());
        allowed.extend(model.constants.iter().map(|c| c.name.clone()));
    }
    if allowed.is_empty() {
        let _ = writeln!(g, "name ::= [a-zA-Z] [a-zA-Z0-9_-]*");
    } else {
        // Longest first, so that no name is a dead end for a longer one sharing its prefix
        // (the sampler handles either order; this keeps the grammar easy to read).
        let mut v: Vec<&String> = allowed.iter().collect();
        v.sort_by(|a, b| b.len().cmp(&a.len()).then(a.cmp(b)));
        let alts: Vec<String> = v.iter().map(|n| literal(n)).collect();
        let _ = writeln!(g, "name ::= {}", alts.join(" | "));
    }
    g
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::demos::train_split;
    use crate::target::TargetDomain;
    use plahx_domains::Domain;

    #[test]
    fn names_follow_the_text_in_every_benchmark_domain_or_not_consistently() {
        // Whatever the answer per domain, it must come from the demonstrations, and the
        // query's identifiers must then cover the query's own ground truth.
        for d in Domain::ALL {
            let t = TargetDomain::builtin(d);
            let shots = train_split(&t, 8, &Default::default()).unwrap();
            let (train, test) = shots.split_at(6);
            if names_follow_text(train) {
                for q in test {
                    let ids = text_identifiers(&q.text);
                    for n in object_names(&q.z) {
                        assert!(ids.contains(&n), "{d}: `{n}` not in {:?}", q.text);
                    }
                }
            }
        }
    }

    #[test]
    fn object_names_skip_types() {
        assert_eq!(
            object_names("(:objects a b - block r - rod)\n(:init)"),
            vec!["a", "b", "r"]
        );
    }

    #[test]
    fn literals_are_escaped() {
        assert_eq!(literal("a\"b\\c"), "\"a\\\"b\\\\c\"");
    }
}
