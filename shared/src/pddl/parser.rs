//! From s-expressions to the syntax tree ([`super::ast`]).
//!
//! This pass checks *shape* only (is this a well-formed `:action`? a typed list?), and refuses
//! sections the planner will never read (`:functions`, `:durative-action`, `:derived`, …) at
//! their position. Meaning (does this predicate exist, is the arity right) is checked in
//! [`super::model`].

use super::ast::*;
use super::sexpr::{self, SExpr};
use super::source::{Diagnostic, SourceFile, Span};

type Result<T> = std::result::Result<T, Diagnostic>;

struct Parser<'a> {
    src: &'a SourceFile,
}

/// Parses the text of a domain file into its syntax tree.
///
/// ```
/// use plahx_core::pddl::{parse_domain_ast, SourceFile};
/// let src = SourceFile::new("d.pddl", "(define (domain d) (:predicates (p ?x)) \
///     (:action a :parameters (?x) :precondition (p ?x) :effect (not (p ?x))))");
/// let d = parse_domain_ast(&src).unwrap();
/// assert_eq!(d.name.text, "d");
/// assert_eq!(d.actions.len(), 1);
/// ```
pub fn parse_domain_ast(src: &SourceFile) -> Result<Domain> {
    let top = single_define(src)?;
    Parser { src }.domain(&top)
}

/// Parses the text of a problem file into its syntax tree.
pub fn parse_problem_ast(src: &SourceFile) -> Result<Problem> {
    let top = single_define(src)?;
    Parser { src }.problem(&top)
}

/// Parses a minimal abstraction Z = ⟨objects, initial atoms, goal atoms⟩: the three sections
/// `(:objects …) (:init …) (:goal …)` at top level, without `define`. The goal section lists
/// literals directly (an `(and …)` wrapper is accepted too). The result is a problem syntax
/// tree for `domain`, with every span pointing into the Z text.
///
/// ```
/// use plahx_core::pddl::{parse_abstraction_ast, SourceFile};
/// let z = SourceFile::new("z.txt", "(:objects b1 b2 - block)\n(:init (clear b1))\n(:goal (on b1 b2))");
/// let p = parse_abstraction_ast(&z, "blocks").unwrap();
/// assert_eq!(p.objects.len(), 2);
/// assert_eq!(p.domain.text, "blocks");
/// ```
pub fn parse_abstraction_ast(src: &SourceFile, domain: &str) -> Result<Problem> {
    let top = sexpr::read(src)?;
    let parser = Parser { src };
    let mut objects = None;
    let mut init = None;
    let mut goal = None;
    for sec in &top {
        let parts = parser.list(sec, "a section `(:objects …)`, `(:init …)` or `(:goal …)`")?;
        match parts.first().and_then(SExpr::as_atom) {
            Some(":objects") if objects.is_none() => {
                objects = Some(parser.typed_list(&parts[1..], false)?)
            }
            Some(":init") if init.is_none() => {
                init = Some(
                    parts[1..]
                        .iter()
                        .map(|f| parser.init_item(f))
                        .collect::<Result<Vec<_>>>()?,
                )
            }
            Some(":goal") if goal.is_none() => {
                let literals = if parts.len() == 2 && parts[1].head() == Some("and") {
                    parser.condition(&parts[1])?
                } else {
                    Condition::And(
                        parts[1..]
                            .iter()
                            .map(|c| parser.condition(c))
                            .collect::<Result<Vec<_>>>()?,
                        sec.span(),
                    )
                };
                goal = Some(literals);
            }
            Some(k @ (":objects" | ":init" | ":goal")) => {
                return Err(parser.err(sec.span(), format!("duplicate `{k}` section")))
            }
            _ => {
                return Err(parser.err(
                    sec.span(),
                    "expected a section `(:objects …)`, `(:init …)` or `(:goal …)`",
                ))
            }
        }
    }
    let end = Span::new(src.text().len(), src.text().len());
    let missing =
        |what: &str| parser.err(end, format!("the abstraction has no `({what} …)` section"));
    Ok(Problem {
        name: Name {
            text: "abstraction".into(),
            span: end,
        },
        domain: Name {
            text: domain.to_string(),
            span: end,
        },
        requirements: Vec::new(),
        objects: objects.ok_or_else(|| missing(":objects"))?,
        init: init.ok_or_else(|| missing(":init"))?,
        goal: goal.ok_or_else(|| missing(":goal"))?,
        span: Span::new(0, src.text().len()),
    })
}

fn single_define(src: &SourceFile) -> Result<SExpr> {
    let mut top = sexpr::read(src)?;
    if top.is_empty() {
        return Err(src.error(
            Span::new(0, src.text().len()),
            "empty file: expected `(define …)`",
        ));
    }
    if top.len() > 1 {
        return Err(src.error(
            top[1].span(),
            "unexpected text after the closing `)` of `define`",
        ));
    }
    let e = top.pop().unwrap();
    if e.head() != Some("define") {
        return Err(src.error(e.span(), "expected `(define …)`"));
    }
    Ok(e)
}

impl<'a> Parser<'a> {
    fn err(&self, span: Span, msg: impl Into<String>) -> Diagnostic {
        self.src.error(span, msg)
    }

    fn unsupported(&self, span: Span, what: &str) -> Diagnostic {
        self.err(
            span,
            format!("unsupported construct `{what}` at {}", self.src_pos(span)),
        )
        .with_note(
            "supported: STRIPS with :typing, :negative-preconditions, :equality and constants",
        )
    }

    fn src_pos(&self, span: Span) -> String {
        let (l, c) = self.src.line_col(span.start as usize);
        format!("{}:{l}:{c}", self.src.name())
    }

    fn list<'e>(&self, e: &'e SExpr, what: &str) -> Result<&'e [SExpr]> {
        e.as_list()
            .ok_or_else(|| self.err(e.span(), format!("expected {what} in parentheses")))
    }

    fn name(&self, e: &SExpr, what: &str) -> Result<Name> {
        match e {
            SExpr::Atom(t, s) if !t.starts_with('?') && !t.starts_with(':') => Ok(Name {
                text: t.clone(),
                span: *s,
            }),
            _ => Err(self.err(e.span(), format!("expected {what}"))),
        }
    }

    fn variable(&self, e: &SExpr) -> Result<Name> {
        match e {
            SExpr::Atom(t, s) if t.starts_with('?') && t.len() > 1 => Ok(Name {
                text: t.clone(),
                span: *s,
            }),
            _ => Err(self.err(e.span(), "expected a `?variable`")),
        }
    }

    /// `(domain NAME)` or `(problem NAME)` or `(:domain NAME)`.
    fn header(&self, e: &SExpr, key: &str) -> Result<Name> {
        let items = self.list(e, &format!("`({key} NAME)`"))?;
        if items.len() != 2 || items[0].as_atom() != Some(key) {
            return Err(self.err(e.span(), format!("expected `({key} NAME)`")));
        }
        self.name(
            &items[1],
            &format!("the {} name", key.trim_start_matches(':')),
        )
    }

    /// A typed list: `a b - t c - (either u v) d`. `variables` selects `?x` entries.
    fn typed_list(&self, items: &[SExpr], variables: bool) -> Result<Vec<TypedName>> {
        let mut out = Vec::new();
        let mut pending: Vec<Name> = Vec::new();
        let mut i = 0;
        while i < items.len() {
            if items[i].as_atom() == Some("-") {
                if pending.is_empty() {
                    return Err(self.err(items[i].span(), "`-` with no names before it"));
                }
                let Some(ty) = items.get(i + 1) else {
                    return Err(self.err(items[i].span(), "`-` must be followed by a type"));
                };
                let types = match ty {
                    SExpr::List(parts, span) => {
                        if parts.first().and_then(SExpr::as_atom) != Some("either")
                            || parts.len() < 2
                        {
                            return Err(self.err(*span, "expected a type name or `(either t …)`"));
                        }
                        parts[1..]
                            .iter()
                            .map(|p| self.name(p, "a type name"))
                            .collect::<Result<Vec<_>>>()?
                    }
                    atom => vec![self.name(atom, "a type name")?],
                };
                for n in pending.drain(..) {
                    out.push(TypedName {
                        name: n,
                        types: types.clone(),
                    });
                }
                i += 2;
                continue;
            }
            // `?x -ball` (PDDLGym's easygripper) reads as the one word `-ball`; Fast Downward
            // refuses it too. Say what is wrong instead of "expected a variable" or, in an
            // object list, silently declaring an object named `-ball`.
            if let SExpr::Atom(t, s) = &items[i] {
                if t.len() > 1 && t.starts_with('-') {
                    return Err(self.err(
                        *s,
                        format!(
                            "`{t}` is one word: write `- {}` with a space after the type separator `-`",
                            &t[1..]
                        ),
                    ));
                }
            }
            let n = if variables {
                self.variable(&items[i])?
            } else {
                self.name(&items[i], "a name")?
            };
            pending.push(n);
            i += 1;
        }
        out.extend(pending.into_iter().map(|name| TypedName {
            name,
            types: Vec::new(),
        }));
        Ok(out)
    }

    fn requirements(&self, items: &[SExpr]) -> Result<Vec<Name>> {
        items[1..]
            .iter()
            .map(|e| match e {
                SExpr::Atom(t, s) if t.starts_with(':') => Ok(Name {
                    text: t.clone(),
                    span: *s,
                }),
                _ => Err(self.err(e.span(), "expected a requirement such as `:strips`")),
            })
            .collect()
    }

    fn domain(&self, top: &SExpr) -> Result<Domain> {
        let items = top.as_list().unwrap();
        let Some(h) = items.get(1) else {
            return Err(self.err(top.span(), "expected `(domain NAME)` after `define`"));
        };
        let name = self.header(h, "domain")?;
        let mut d = Domain {
            name,
            requirements: Vec::new(),
            types: Vec::new(),
            constants: Vec::new(),
            predicates: Vec::new(),
            actions: Vec::new(),
            span: top.span(),
        };
        let mut seen: Vec<&str> = Vec::new();
        for sec in &items[2..] {
            let parts = self.list(sec, "a domain section such as `(:action …)`")?;
            let Some(key) = parts.first().and_then(SExpr::as_atom) else {
                return Err(self.err(
                    sec.span(),
                    "expected a section keyword such as `:predicates`",
                ));
            };
            if key != ":action" {
                if seen.contains(&key) {
                    return Err(self.err(sec.span(), format!("duplicate `{key}` section")));
                }
                seen.push(key);
            }
            match key {
                ":requirements" => d.requirements = self.requirements(parts)?,
                ":types" => d.types = self.typed_list(&parts[1..], false)?,
                ":constants" => d.constants = self.typed_list(&parts[1..], false)?,
                ":predicates" => {
                    for p in &parts[1..] {
                        let pl = self.list(p, "a predicate declaration `(name ?x …)`")?;
                        let Some(first) = pl.first() else {
                            return Err(self.err(p.span(), "empty predicate declaration"));
                        };
                        d.predicates.push(PredicateDecl {
                            name: self.name(first, "a predicate name")?,
                            params: self.typed_list(&pl[1..], true)?,
                            span: p.span(),
                        });
                    }
                }
                ":action" => d.actions.push(self.action(sec, parts)?),
                ":functions" => {
                    return Err(self.unsupported(sec.span(), ":functions (numeric fluents)"))
                }
                ":derived" => {
                    return Err(self.unsupported(sec.span(), ":derived (derived predicates)"))
                }
                ":durative-action" => {
                    return Err(self.unsupported(sec.span(), ":durative-action (temporal planning)"))
                }
                ":constraints" => return Err(self.unsupported(sec.span(), ":constraints")),
                other => {
                    return Err(self.err(sec.span(), format!("unknown domain section `{other}`")))
                }
            }
        }
        Ok(d)
    }

    fn action(&self, sec: &SExpr, parts: &[SExpr]) -> Result<Action> {
        let Some(n) = parts.get(1) else {
            return Err(self.err(sec.span(), "expected an action name after `:action`"));
        };
        let name = self.name(n, "an action name")?;
        let mut action = Action {
            name,
            parameters: Vec::new(),
            precondition: None,
            effect: None,
            span: sec.span(),
        };
        let mut i = 2;
        let mut seen: Vec<&str> = Vec::new();
        while i < parts.len() {
            let key = match &parts[i] {
                SExpr::Atom(k, _) if k.starts_with(':') => k.as_str(),
                e => {
                    return Err(self.err(
                        e.span(),
                        "expected `:parameters`, `:precondition` or `:effect`",
                    ))
                }
            };
            if seen.contains(&key) {
                return Err(self.err(parts[i].span(), format!("duplicate `{key}` in action")));
            }
            seen.push(key);
            let Some(value) = parts.get(i + 1) else {
                return Err(self.err(parts[i].span(), format!("`{key}` has no value")));
            };
            match key {
                ":parameters" => {
                    let items = self.list(value, "the parameter list")?;
                    action.parameters = self.typed_list(items, true)?;
                }
                ":precondition" => action.precondition = Some(self.condition(value)?),
                ":effect" => action.effect = Some(self.effect(value)?),
                ":duration" => return Err(self.unsupported(parts[i].span(), ":duration")),
                other => {
                    return Err(self.err(parts[i].span(), format!("unknown action key `{other}`")))
                }
            }
            i += 2;
        }
        Ok(action)
    }

    fn term(&self, e: &SExpr) -> Result<Term> {
        match e {
            SExpr::Atom(t, s) if t.starts_with('?') => {
                Ok(Term::Variable(self.variable(e).map(|mut n| {
                    n.span = *s;
                    n
                })?))
            }
            SExpr::Atom(t, s) if !t.starts_with(':') => Ok(Term::Constant(Name {
                text: t.clone(),
                span: *s,
            })),
            SExpr::List(_, s) => Err(self.unsupported(*s, "function term (object fluents)")),
            _ => Err(self.err(e.span(), "expected a `?variable` or an object name")),
        }
    }

    fn atom(&self, e: &SExpr) -> Result<Atom> {
        let items = self.list(e, "an atom `(predicate …)`")?;
        let Some(first) = items.first() else {
            return Err(self.err(e.span(), "empty atom `()`"));
        };
        Ok(Atom {
            predicate: self.name(first, "a predicate name")?,
            args: items[1..]
                .iter()
                .map(|a| self.term(a))
                .collect::<Result<_>>()?,
            span: e.span(),
        })
    }

    fn condition(&self, e: &SExpr) -> Result<Condition> {
        let span = e.span();
        let items = self.list(e, "a condition")?;
        let Some(head) = items.first() else {
            return Ok(Condition::And(Vec::new(), span));
        };
        let args = &items[1..];
        let arity = |n: usize, what: &str| -> Result<()> {
            if args.len() == n {
                Ok(())
            } else {
                Err(self.err(
                    span,
                    format!("`{what}` takes {n} argument(s), found {}", args.len()),
                ))
            }
        };
        Ok(match head.as_atom() {
            Some("and") => Condition::And(
                args.iter()
                    .map(|a| self.condition(a))
                    .collect::<Result<_>>()?,
                span,
            ),
            Some("or") => Condition::Or(
                args.iter()
                    .map(|a| self.condition(a))
                    .collect::<Result<_>>()?,
                span,
            ),
            Some("not") => {
                arity(1, "not")?;
                Condition::Not(Box::new(self.condition(&args[0])?), span)
            }
            Some("imply") => {
                arity(2, "imply")?;
                Condition::Imply(
                    Box::new(self.condition(&args[0])?),
                    Box::new(self.condition(&args[1])?),
                    span,
                )
            }
            Some(q @ ("exists" | "forall")) => {
                arity(2, q)?;
                let vars =
                    self.typed_list(self.list(&args[0], "the quantified variables")?, true)?;
                let body = Box::new(self.condition(&args[1])?);
                if q == "exists" {
                    Condition::Exists(vars, body, span)
                } else {
                    Condition::Forall(vars, body, span)
                }
            }
            Some("=") => {
                arity(2, "=")?;
                Condition::Equal(self.term(&args[0])?, self.term(&args[1])?, span)
            }
            Some(op @ ("<" | ">" | "<=" | ">=")) => {
                return Err(self.unsupported(span, &format!("({op} …) numeric comparison")))
            }
            Some("preference") => return Err(self.unsupported(span, "preference")),
            Some(kw) if kw.starts_with(':') || kw.starts_with('?') => {
                return Err(self.err(head.span(), format!("`{kw}` cannot start a condition")))
            }
            Some(_) => Condition::Atom(self.atom(e)?),
            None => return Err(self.err(head.span(), "a condition cannot start with a list")),
        })
    }

    fn effect(&self, e: &SExpr) -> Result<Effect> {
        let span = e.span();
        let items = self.list(e, "an effect")?;
        let Some(head) = items.first() else {
            return Ok(Effect::And(Vec::new(), span));
        };
        let args = &items[1..];
        Ok(match head.as_atom() {
            Some("and") => Effect::And(
                args.iter().map(|a| self.effect(a)).collect::<Result<_>>()?,
                span,
            ),
            Some("not") => {
                if args.len() != 1 {
                    return Err(self.err(span, "`not` takes one atom"));
                }
                Effect::Delete(self.atom(&args[0])?, span)
            }
            Some("when") => {
                if args.len() != 2 {
                    return Err(self.err(span, "`when` takes a condition and an effect"));
                }
                Effect::When(
                    self.condition(&args[0])?,
                    Box::new(self.effect(&args[1])?),
                    span,
                )
            }
            Some("forall") => {
                if args.len() != 2 {
                    return Err(self.err(span, "`forall` takes variables and an effect"));
                }
                let vars =
                    self.typed_list(self.list(&args[0], "the quantified variables")?, true)?;
                Effect::Forall(vars, Box::new(self.effect(&args[1])?), span)
            }
            Some(op @ ("increase" | "decrease" | "assign" | "scale-up" | "scale-down")) => {
                Effect::Numeric(op.to_string(), span)
            }
            Some(kw) if kw.starts_with(':') || kw.starts_with('?') => {
                return Err(self.err(head.span(), format!("`{kw}` cannot start an effect")))
            }
            Some(_) => Effect::Add(self.atom(e)?),
            None => return Err(self.err(head.span(), "an effect cannot start with a list")),
        })
    }

    fn problem(&self, top: &SExpr) -> Result<Problem> {
        let items = top.as_list().unwrap();
        let Some(h) = items.get(1) else {
            return Err(self.err(top.span(), "expected `(problem NAME)` after `define`"));
        };
        let name = self.header(h, "problem")?;
        let mut domain = None;
        let mut requirements = Vec::new();
        let mut objects = Vec::new();
        let mut init = Vec::new();
        let mut goal = None;
        let mut seen: Vec<&str> = Vec::new();
        for sec in &items[2..] {
            let parts = self.list(sec, "a problem section such as `(:init …)`")?;
            let Some(key) = parts.first().and_then(SExpr::as_atom) else {
                return Err(self.err(sec.span(), "expected a section keyword such as `:init`"));
            };
            if seen.contains(&key) {
                return Err(self.err(sec.span(), format!("duplicate `{key}` section")));
            }
            seen.push(key);
            match key {
                ":domain" => domain = Some(self.header(sec, ":domain")?),
                ":requirements" => requirements = self.requirements(parts)?,
                ":objects" => objects = self.typed_list(&parts[1..], false)?,
                ":init" => {
                    for f in &parts[1..] {
                        init.push(self.init_item(f)?);
                    }
                }
                ":goal" => {
                    if parts.len() != 2 {
                        return Err(self.err(sec.span(), "`:goal` takes exactly one condition"));
                    }
                    goal = Some(self.condition(&parts[1])?);
                }
                ":metric" => return Err(self.unsupported(sec.span(), ":metric")),
                ":constraints" => return Err(self.unsupported(sec.span(), ":constraints")),
                other => {
                    return Err(self.err(sec.span(), format!("unknown problem section `{other}`")))
                }
            }
        }
        let domain =
            domain.ok_or_else(|| self.err(top.span(), "the problem has no `(:domain NAME)`"))?;
        let goal = goal.ok_or_else(|| self.err(top.span(), "the problem has no `(:goal …)`"))?;
        Ok(Problem {
            name,
            domain,
            requirements,
            objects,
            init,
            goal,
            span: top.span(),
        })
    }

    fn init_item(&self, f: &SExpr) -> Result<InitItem> {
        match f.head() {
            Some("=") => Err(self.unsupported(f.span(), "(= …) numeric initial value")),
            Some("at")
                if f.as_list()
                    .map(|l| {
                        l.len() == 3 && l[1].as_atom().is_some_and(|a| a.parse::<f64>().is_ok())
                    })
                    .unwrap_or(false) =>
            {
                Err(self.unsupported(f.span(), "timed initial literal"))
            }
            Some("not") => {
                let l = f.as_list().unwrap();
                if l.len() != 2 {
                    return Err(self.err(f.span(), "`not` takes one atom"));
                }
                Ok(InitItem::Negated(self.atom(&l[1])?, f.span()))
            }
            Some("and" | "or" | "forall" | "exists" | "when") => {
                Err(self.err(f.span(), "`:init` holds ground atoms only, not formulas"))
            }
            _ => Ok(InitItem::Atom(self.atom(f)?)),
        }
    }
}
