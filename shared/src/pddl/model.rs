//! The checked, index-based lifted model: what grounding and validation read.
//!
//! [`DomainModel::from_ast`] and [`LiftedTask::from_ast`] resolve every name of the syntax tree
//! to an index (types, predicates, objects, parameters), check arities and declarations, and
//! lower conditions and effects to the STRIPS normal form this planner supports: a schema is a
//! conjunction of positive and negative literals and (in)equalities, and its effect a set of
//! added and deleted atoms. Anything richer is refused here, at its source position.
//!
//! Objects are numbered with the domain's constants first, so a constant has the same index in
//! the domain and in every problem.

use super::ast::{self, Condition, Effect, Term};
use super::source::{Diagnostic, SourceFile, Span};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;

type Result<T> = std::result::Result<T, Diagnostic>;

pub type TypeId = u32;
pub type PredicateId = u32;
pub type ObjectId = u32;

/// Requirements whose constructs the planner implements.
pub const SUPPORTED_REQUIREMENTS: &[&str] =
    &[":strips", ":typing", ":negative-preconditions", ":equality"];

const KNOWN_REQUIREMENTS: &[&str] = &[
    ":strips",
    ":typing",
    ":negative-preconditions",
    ":equality",
    ":disjunctive-preconditions",
    ":existential-preconditions",
    ":universal-preconditions",
    ":quantified-preconditions",
    ":conditional-effects",
    ":fluents",
    ":numeric-fluents",
    ":object-fluents",
    ":adl",
    ":durative-actions",
    ":duration-inequalities",
    ":continuous-effects",
    ":derived-predicates",
    ":timed-initial-literals",
    ":preferences",
    ":constraints",
    ":action-costs",
];

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct TypeInfo {
    pub name: String,
    /// `None` only for the root type `object` (index 0).
    pub parent: Option<TypeId>,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct PredicateSig {
    pub name: String,
    /// For each argument, the types it may take (more than one with `either`).
    pub params: Vec<Vec<TypeId>>,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct ObjectInfo {
    pub name: String,
    pub ty: TypeId,
}

/// An argument of a lifted atom.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Arg {
    Param(u32),
    Object(ObjectId),
}

#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct LiftedAtom {
    pub predicate: PredicateId,
    pub args: Vec<Arg>,
}

#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Parameter {
    pub name: String,
    /// Alternatives (`either`); `[0]` is `object`.
    pub types: Vec<TypeId>,
}

/// An action schema in STRIPS normal form.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Schema {
    pub name: String,
    pub params: Vec<Parameter>,
    pub pre: Vec<LiftedAtom>,
    pub pre_neg: Vec<LiftedAtom>,
    pub equal: Vec<(Arg, Arg)>,
    pub not_equal: Vec<(Arg, Arg)>,
    pub add: Vec<LiftedAtom>,
    pub del: Vec<LiftedAtom>,
}

/// A checked domain.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct DomainModel {
    pub name: String,
    pub file: String,
    pub requirements: Vec<String>,
    pub types: Vec<TypeInfo>,
    pub predicates: Vec<PredicateSig>,
    pub constants: Vec<ObjectInfo>,
    pub schemas: Vec<Schema>,
}

/// A ground atom over object indices.
#[derive(Clone, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct GroundAtom {
    pub predicate: PredicateId,
    pub args: Vec<ObjectId>,
}

/// A checked problem together with its domain: the lifted planning task.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct LiftedTask {
    pub domain: DomainModel,
    pub problem_name: String,
    pub problem_file: String,
    /// Domain constants first, then the problem's objects.
    pub objects: Vec<ObjectInfo>,
    pub init: Vec<GroundAtom>,
    pub goal_pos: Vec<GroundAtom>,
    pub goal_neg: Vec<GroundAtom>,
    /// Set when the goal contains an equality between distinct objects (or an inequality
    /// between equal ones): no state satisfies it.
    pub goal_contradiction: Option<String>,
    /// For each type, every object of that type or of a subtype, ascending.
    pub type_members: Vec<Vec<ObjectId>>,
}

fn is_subtype(types: &[TypeInfo], mut t: TypeId, of: TypeId) -> bool {
    loop {
        if t == of {
            return true;
        }
        match types[t as usize].parent {
            Some(p) => t = p,
            None => return false,
        }
    }
}

impl DomainModel {
    /// Checks and lowers a parsed domain; warnings are appended to `warnings`.
    ///
    /// ```
    /// use plahx_core::pddl::{parse_domain_ast, DomainModel, SourceFile};
    /// let src = SourceFile::new("d.pddl", "(define (domain d) (:predicates (p ?x)) \
    ///     (:action a :parameters (?x) :precondition (q ?x) :effect (p ?x)))");
    /// let ast = parse_domain_ast(&src).unwrap();
    /// let err = DomainModel::from_ast(&ast, &src, &mut vec![]).unwrap_err();
    /// assert!(err.message.contains("unknown predicate `q`"));
    /// ```
    pub fn from_ast(
        d: &ast::Domain,
        src: &SourceFile,
        warnings: &mut Vec<Diagnostic>,
    ) -> Result<DomainModel> {
        let requirements = check_requirements(&d.requirements, src)?;
        let has = |r: &str| requirements.iter().any(|x| x == r);
        let mut m = DomainModel {
            name: d.name.text.clone(),
            file: src.name().to_string(),
            requirements: requirements.clone(),
            types: vec![TypeInfo {
                name: "object".into(),
                parent: None,
            }],
            predicates: Vec::new(),
            constants: Vec::new(),
            schemas: Vec::new(),
        };
        // Types: declare every name first (parents may be declared later or implicitly).
        let mut type_ids: HashMap<String, TypeId> = HashMap::from([("object".to_string(), 0)]);
        if !d.types.is_empty() && !has(":typing") {
            warnings.push(src.warning(
                d.types[0].name.span,
                "`:types` used without declaring the `:typing` requirement",
            ));
        }
        let mut declared_span: HashMap<String, Span> = HashMap::new();
        for t in &d.types {
            if t.types.len() > 1 {
                return Err(src.error(
                    t.name.span,
                    "unsupported construct `either` as the parent of a type",
                ));
            }
            if t.name.text == "object" {
                if t.types.first().is_some_and(|p| p.text != "object") {
                    return Err(
                        src.error(t.name.span, "the root type `object` cannot have a parent")
                    );
                }
                continue;
            }
            if let Some(prev) = declared_span.insert(t.name.text.clone(), t.name.span) {
                let (l, c) = src.line_col(prev.start as usize);
                return Err(src
                    .error(t.name.span, format!("duplicate type `{}`", t.name.text))
                    .with_note(format!("first declared at {}:{l}:{c}", src.name())));
            }
            intern_type(&mut m.types, &mut type_ids, &t.name.text);
        }
        for t in &d.types {
            if t.name.text == "object" {
                continue;
            }
            let id = type_ids[&t.name.text];
            let parent = match t.types.first() {
                Some(p) => intern_type(&mut m.types, &mut type_ids, &p.text),
                None => 0,
            };
            if parent == id {
                return Err(src.error(
                    t.name.span,
                    format!("type `{}` is its own parent", t.name.text),
                ));
            }
            m.types[id as usize].parent = Some(parent);
        }
        for (i, t) in m.types.iter_mut().enumerate().skip(1) {
            if t.parent.is_none() {
                // Implicitly declared as a parent only: a child of `object`.
                let _ = i;
                t.parent = Some(0);
            }
        }
        // Cycles: walking up from any type must reach `object` within |types| steps.
        for (i, t) in m.types.iter().enumerate() {
            let mut cur = i as TypeId;
            for _ in 0..=m.types.len() {
                match m.types[cur as usize].parent {
                    Some(p) => cur = p,
                    None => break,
                }
            }
            if m.types[cur as usize].parent.is_some() {
                let span = declared_span.get(&t.name).copied().unwrap_or(d.name.span);
                return Err(src.error(span, format!("type `{}` is part of a cycle", t.name)));
            }
        }
        let resolve_types = |names: &[ast::Name]| -> Result<Vec<TypeId>> {
            if names.is_empty() {
                return Ok(vec![0]);
            }
            names
                .iter()
                .map(|n| {
                    type_ids
                        .get(&n.text)
                        .copied()
                        .ok_or_else(|| src.error(n.span, format!("unknown type `{}`", n.text)))
                })
                .collect()
        };
        // Constants.
        let mut const_ids: HashMap<String, ObjectId> = HashMap::new();
        for c in &d.constants {
            let ty = resolve_types(&c.types)?;
            if ty.len() > 1 {
                return Err(src.error(
                    c.name.span,
                    "unsupported construct `either` as the type of a constant",
                ));
            }
            if const_ids.contains_key(&c.name.text) {
                return Err(src.error(c.name.span, format!("duplicate constant `{}`", c.name.text)));
            }
            const_ids.insert(c.name.text.clone(), m.constants.len() as ObjectId);
            m.constants.push(ObjectInfo {
                name: c.name.text.clone(),
                ty: ty[0],
            });
        }
        // Predicates.
        let mut pred_ids: HashMap<String, PredicateId> = HashMap::new();
        for p in &d.predicates {
            if pred_ids.contains_key(&p.name.text) {
                return Err(src.error(
                    p.name.span,
                    format!("duplicate predicate `{}`", p.name.text),
                ));
            }
            // Parameter names of a declaration carry no meaning (IPC logistics declares
            // `(in ?obj ?obj)`), so a repeat is only worth a warning here.
            if let Some(i) = first_duplicate(&p.params) {
                warnings.push(src.warning(
                    p.params[i].name.span,
                    format!(
                        "duplicate parameter `{}` in the declaration of `{}`",
                        p.params[i].name.text, p.name.text
                    ),
                ));
            }
            let params = p
                .params
                .iter()
                .map(|t| resolve_types(&t.types))
                .collect::<Result<Vec<_>>>()?;
            pred_ids.insert(p.name.text.clone(), m.predicates.len() as PredicateId);
            m.predicates.push(PredicateSig {
                name: p.name.text.clone(),
                params,
            });
        }
        // Schemas.
        let mut action_names: HashMap<String, Span> = HashMap::new();
        for a in &d.actions {
            if action_names
                .insert(a.name.text.clone(), a.name.span)
                .is_some()
            {
                return Err(src.error(a.name.span, format!("duplicate action `{}`", a.name.text)));
            }
            check_unique_vars(&a.parameters, src)?;
            let params = a
                .parameters
                .iter()
                .map(|t| {
                    Ok(Parameter {
                        name: t.name.text.clone(),
                        types: resolve_types(&t.types)?,
                    })
                })
                .collect::<Result<Vec<_>>>()?;
            let scope: HashMap<&str, u32> = a
                .parameters
                .iter()
                .enumerate()
                .map(|(i, t)| (t.name.text.as_str(), i as u32))
                .collect();
            let cx = AtomContext {
                src,
                predicates: &m.predicates,
                pred_ids: &pred_ids,
                objects: &const_ids,
                scope: Some(&scope),
                object_kind: "constant",
            };
            let mut schema = Schema {
                name: a.name.text.clone(),
                params,
                pre: Vec::new(),
                pre_neg: Vec::new(),
                equal: Vec::new(),
                not_equal: Vec::new(),
                add: Vec::new(),
                del: Vec::new(),
            };
            if let Some(pre) = &a.precondition {
                lower_precondition(pre, &cx, &requirements, warnings, &mut schema)?;
            }
            if let Some(eff) = &a.effect {
                let mut adds: Vec<(LiftedAtom, Span)> = Vec::new();
                let mut dels: Vec<(LiftedAtom, Span)> = Vec::new();
                lower_effect(eff, &cx, &mut adds, &mut dels)?;
                for (atom, span) in &adds {
                    if let Some((_, dspan)) = dels.iter().find(|(d, _)| d == atom) {
                        let (l, c) = src.line_col(dspan.start as usize);
                        return Err(src
                            .error(
                                *span,
                                "this atom is both added and deleted by the same action",
                            )
                            .with_note(format!("deleted at {}:{l}:{c}", src.name())));
                    }
                }
                schema.add = dedup(adds.into_iter().map(|(a, _)| a).collect());
                schema.del = dedup(dels.into_iter().map(|(a, _)| a).collect());
            }
            m.schemas.push(schema);
        }
        Ok(m)
    }

    /// Whether type `t` is `of` or a subtype of it.
    pub fn is_subtype(&self, t: TypeId, of: TypeId) -> bool {
        is_subtype(&self.types, t, of)
    }

    pub fn predicate_id(&self, name: &str) -> Option<PredicateId> {
        self.predicates
            .iter()
            .position(|p| p.name == name)
            .map(|i| i as PredicateId)
    }

    pub fn schema_id(&self, name: &str) -> Option<usize> {
        self.schemas.iter().position(|s| s.name == name)
    }
}

fn intern_type(types: &mut Vec<TypeInfo>, ids: &mut HashMap<String, TypeId>, name: &str) -> TypeId {
    if let Some(&id) = ids.get(name) {
        return id;
    }
    let id = types.len() as TypeId;
    types.push(TypeInfo {
        name: name.to_string(),
        parent: None,
    });
    ids.insert(name.to_string(), id);
    id
}

fn dedup<T: PartialEq>(v: Vec<T>) -> Vec<T> {
    let mut out: Vec<T> = Vec::with_capacity(v.len());
    for x in v {
        if !out.contains(&x) {
            out.push(x);
        }
    }
    out
}

fn check_requirements(reqs: &[ast::Name], src: &SourceFile) -> Result<Vec<String>> {
    let mut out = Vec::new();
    for r in reqs {
        if !KNOWN_REQUIREMENTS.contains(&r.text.as_str()) {
            return Err(src.error(r.span, format!("unknown requirement `{}`", r.text)));
        }
        if !SUPPORTED_REQUIREMENTS.contains(&r.text.as_str()) {
            let (l, c) = src.line_col(r.span.start as usize);
            return Err(src
                .error(
                    r.span,
                    format!(
                        "unsupported requirement `{}` at {}:{l}:{c}",
                        r.text,
                        src.name()
                    ),
                )
                .with_note("supported: :strips, :typing, :negative-preconditions, :equality"));
        }
        out.push(r.text.clone());
    }
    Ok(out)
}

fn first_duplicate(params: &[ast::TypedName]) -> Option<usize> {
    (0..params.len()).find(|&i| {
        params[..i]
            .iter()
            .any(|q| q.name.text == params[i].name.text)
    })
}

fn check_unique_vars(params: &[ast::TypedName], src: &SourceFile) -> Result<()> {
    match first_duplicate(params) {
        Some(i) => Err(src.error(
            params[i].name.span,
            format!("duplicate parameter `{}`", params[i].name.text),
        )),
        None => Ok(()),
    }
}

/// What an atom's names resolve against.
struct AtomContext<'a> {
    src: &'a SourceFile,
    predicates: &'a [PredicateSig],
    pred_ids: &'a HashMap<String, PredicateId>,
    objects: &'a HashMap<String, ObjectId>,
    /// Parameters in scope (schemas); `None` in problems, where variables are errors.
    scope: Option<&'a HashMap<&'a str, u32>>,
    object_kind: &'a str,
}

impl AtomContext<'_> {
    fn term(&self, t: &Term) -> Result<Arg> {
        match t {
            Term::Variable(n) => match self.scope.and_then(|s| s.get(n.text.as_str())) {
                Some(&i) => Ok(Arg::Param(i)),
                None if self.scope.is_some() => Err(self
                    .src
                    .error(n.span, format!("undeclared parameter `{}`", n.text))),
                None => Err(self
                    .src
                    .error(n.span, format!("variable `{}` outside any action", n.text))),
            },
            Term::Constant(n) => self
                .objects
                .get(&n.text)
                .map(|&o| Arg::Object(o))
                .ok_or_else(|| {
                    self.src
                        .error(n.span, format!("unknown {} `{}`", self.object_kind, n.text))
                }),
        }
    }

    fn atom(&self, a: &ast::Atom) -> Result<LiftedAtom> {
        let Some(&pid) = self.pred_ids.get(&a.predicate.text) else {
            return Err(self.src.error(
                a.predicate.span,
                format!("unknown predicate `{}`", a.predicate.text),
            ));
        };
        let sig = &self.predicates[pid as usize];
        if sig.params.len() != a.args.len() {
            return Err(self.src.error(
                a.span,
                format!(
                    "wrong arity: `{}` takes {} argument(s), found {}",
                    sig.name,
                    sig.params.len(),
                    a.args.len()
                ),
            ));
        }
        Ok(LiftedAtom {
            predicate: pid,
            args: a.args.iter().map(|t| self.term(t)).collect::<Result<_>>()?,
        })
    }
}

fn refuse(src: &SourceFile, span: Span, what: &str) -> Diagnostic {
    let (l, c) = src.line_col(span.start as usize);
    src.error(
        span,
        format!("unsupported construct `{what}` at {}:{l}:{c}", src.name()),
    )
    .with_note("supported: STRIPS with :typing, :negative-preconditions, :equality and constants")
}

fn lower_precondition(
    c: &Condition,
    cx: &AtomContext,
    reqs: &[String],
    warnings: &mut Vec<Diagnostic>,
    out: &mut Schema,
) -> Result<()> {
    let src = cx.src;
    match c {
        Condition::And(parts, _) => {
            for p in parts {
                lower_precondition(p, cx, reqs, warnings, out)?;
            }
        }
        Condition::Atom(a) => {
            let atom = cx.atom(a)?;
            if !out.pre.contains(&atom) {
                out.pre.push(atom);
            }
        }
        Condition::Equal(x, y, span) => {
            if !reqs.iter().any(|r| r == ":equality") {
                warnings.push(src.warning(
                    *span,
                    "`=` used without declaring the `:equality` requirement",
                ));
            }
            out.equal.push((cx.term(x)?, cx.term(y)?));
        }
        Condition::Not(inner, span) => match inner.as_ref() {
            Condition::Atom(a) => {
                if !reqs.iter().any(|r| r == ":negative-preconditions") {
                    warnings.push(src.warning(
                        *span,
                        "negative precondition used without declaring `:negative-preconditions` (accepted)",
                    ));
                }
                let atom = cx.atom(a)?;
                if !out.pre_neg.contains(&atom) {
                    out.pre_neg.push(atom);
                }
            }
            Condition::Equal(x, y, _) => {
                if !reqs.iter().any(|r| r == ":equality") {
                    warnings.push(src.warning(
                        *span,
                        "`=` used without declaring the `:equality` requirement",
                    ));
                }
                out.not_equal.push((cx.term(x)?, cx.term(y)?));
            }
            other => return Err(refuse(src, other.span(), "negation of a compound formula")),
        },
        Condition::Or(_, s) => return Err(refuse(src, *s, "or")),
        Condition::Imply(_, _, s) => return Err(refuse(src, *s, "imply")),
        Condition::Exists(_, _, s) => return Err(refuse(src, *s, "exists")),
        Condition::Forall(_, _, s) => return Err(refuse(src, *s, "forall")),
    }
    Ok(())
}

fn lower_effect(
    e: &Effect,
    cx: &AtomContext,
    adds: &mut Vec<(LiftedAtom, Span)>,
    dels: &mut Vec<(LiftedAtom, Span)>,
) -> Result<()> {
    match e {
        Effect::And(parts, _) => {
            for p in parts {
                lower_effect(p, cx, adds, dels)?;
            }
        }
        Effect::Add(a) => adds.push((cx.atom(a)?, a.span)),
        Effect::Delete(a, s) => dels.push((cx.atom(a)?, *s)),
        Effect::When(_, _, s) => return Err(refuse(cx.src, *s, "when (conditional effect)")),
        Effect::Forall(_, _, s) => return Err(refuse(cx.src, *s, "forall (universal effect)")),
        Effect::Numeric(op, s) => {
            return Err(refuse(
                cx.src,
                *s,
                &format!("{op} (numeric effect / action costs)"),
            ))
        }
    }
    Ok(())
}

impl LiftedTask {
    /// Checks a parsed problem against a checked domain.
    pub fn from_ast(
        domain: &DomainModel,
        p: &ast::Problem,
        src: &SourceFile,
        warnings: &mut Vec<Diagnostic>,
    ) -> Result<LiftedTask> {
        if p.domain.text != domain.name {
            return Err(src.error(
                p.domain.span,
                format!(
                    "the problem is for domain `{}`, but the domain file defines `{}`",
                    p.domain.text, domain.name
                ),
            ));
        }
        let reqs = {
            let mut r = domain.requirements.clone();
            r.extend(check_requirements(&p.requirements, src)?);
            r
        };
        let type_ids: HashMap<&str, TypeId> = domain
            .types
            .iter()
            .enumerate()
            .map(|(i, t)| (t.name.as_str(), i as TypeId))
            .collect();
        let mut objects = domain.constants.clone();
        let mut object_ids: HashMap<String, ObjectId> = objects
            .iter()
            .enumerate()
            .map(|(i, o)| (o.name.clone(), i as ObjectId))
            .collect();
        let n_constants = objects.len();
        for o in &p.objects {
            if o.types.len() > 1 {
                return Err(src.error(
                    o.name.span,
                    "unsupported construct `either` as the type of an object",
                ));
            }
            let ty = match o.types.first() {
                None => 0,
                Some(t) => *type_ids
                    .get(t.text.as_str())
                    .ok_or_else(|| src.error(t.span, format!("unknown type `{}`", t.text)))?,
            };
            if let Some(&prev) = object_ids.get(&o.name.text) {
                if (prev as usize) < n_constants && objects[prev as usize].ty == ty {
                    warnings.push(src.warning(
                        o.name.span,
                        format!(
                            "object `{}` repeats a domain constant; the constant is used",
                            o.name.text
                        ),
                    ));
                    continue;
                }
                return Err(src.error(o.name.span, format!("duplicate object `{}`", o.name.text)));
            }
            object_ids.insert(o.name.text.clone(), objects.len() as ObjectId);
            objects.push(ObjectInfo {
                name: o.name.text.clone(),
                ty,
            });
        }
        let pred_ids: HashMap<String, PredicateId> = domain
            .predicates
            .iter()
            .enumerate()
            .map(|(i, p)| (p.name.clone(), i as PredicateId))
            .collect();
        let cx = AtomContext {
            src,
            predicates: &domain.predicates,
            pred_ids: &pred_ids,
            objects: &object_ids,
            scope: None,
            object_kind: "object",
        };
        let ground = |a: &ast::Atom, warnings: &mut Vec<Diagnostic>| -> Result<GroundAtom> {
            let l = cx.atom(a)?;
            let args: Vec<ObjectId> = l
                .args
                .iter()
                .map(|x| match x {
                    Arg::Object(o) => *o,
                    Arg::Param(_) => unreachable!("problems have no parameters in scope"),
                })
                .collect();
            let sig = &domain.predicates[l.predicate as usize];
            for (i, (&o, allowed)) in args.iter().zip(&sig.params).enumerate() {
                let ot = objects[o as usize].ty;
                if !allowed.iter().any(|&t| domain.is_subtype(ot, t)) {
                    warnings.push(src.warning(
                        a.args[i].name().span,
                        format!(
                            "`{}` is of type `{}`, but argument {} of `{}` expects `{}`",
                            objects[o as usize].name,
                            domain.types[ot as usize].name,
                            i + 1,
                            sig.name,
                            allowed
                                .iter()
                                .map(|&t| domain.types[t as usize].name.as_str())
                                .collect::<Vec<_>>()
                                .join(" or ")
                        ),
                    ));
                }
            }
            Ok(GroundAtom {
                predicate: l.predicate,
                args,
            })
        };
        let mut init = Vec::new();
        for item in &p.init {
            match item {
                ast::InitItem::Atom(a) => init.push(ground(a, warnings)?),
                ast::InitItem::Negated(a, s) => {
                    ground(a, warnings)?;
                    warnings.push(src.warning(
                        *s,
                        "negative literal in `:init` is redundant (closed world) and ignored",
                    ));
                }
            }
        }
        init.sort();
        init.dedup();
        let mut goal_pos = Vec::new();
        let mut goal_neg = Vec::new();
        let mut goal_contradiction = None;
        let mut stack = vec![&p.goal];
        while let Some(c) = stack.pop() {
            match c {
                Condition::And(parts, _) => stack.extend(parts.iter().rev()),
                Condition::Atom(a) => goal_pos.push(ground(a, warnings)?),
                Condition::Not(inner, span) => match inner.as_ref() {
                    Condition::Atom(a) => {
                        if !reqs.iter().any(|r| r == ":negative-preconditions") {
                            warnings.push(src.warning(
                                *span,
                                "negative goal used without declaring `:negative-preconditions` (accepted)",
                            ));
                        }
                        goal_neg.push(ground(a, warnings)?)
                    }
                    Condition::Equal(x, y, s) => {
                        if cx.term(x)? == cx.term(y)? {
                            goal_contradiction = Some(format!(
                                "the goal requires `{}` to differ from itself at {}",
                                x.name().text,
                                pos(src, *s)
                            ));
                        }
                    }
                    other => {
                        return Err(refuse(src, other.span(), "negation of a compound formula"))
                    }
                },
                Condition::Equal(x, y, s) => {
                    if cx.term(x)? != cx.term(y)? {
                        goal_contradiction = Some(format!(
                            "the goal requires distinct objects `{}` and `{}` to be equal at {}",
                            x.name().text,
                            y.name().text,
                            pos(src, *s)
                        ));
                    }
                }
                Condition::Or(_, s) => return Err(refuse(src, *s, "or")),
                Condition::Imply(_, _, s) => return Err(refuse(src, *s, "imply")),
                Condition::Exists(_, _, s) => return Err(refuse(src, *s, "exists")),
                Condition::Forall(_, _, s) => return Err(refuse(src, *s, "forall")),
            }
        }
        goal_pos.sort();
        goal_pos.dedup();
        goal_neg.sort();
        goal_neg.dedup();
        let mut task = LiftedTask {
            domain: domain.clone(),
            problem_name: p.name.text.clone(),
            problem_file: src.name().to_string(),
            objects,
            init,
            goal_pos,
            goal_neg,
            goal_contradiction,
            type_members: Vec::new(),
        };
        task.type_members = (0..task.domain.types.len() as TypeId)
            .map(|t| {
                (0..task.objects.len() as ObjectId)
                    .filter(|&o| task.domain.is_subtype(task.objects[o as usize].ty, t))
                    .collect()
            })
            .collect();
        Ok(task)
    }

    /// Objects that may bind a parameter with these type alternatives, ascending.
    pub fn candidates(&self, types: &[TypeId]) -> Vec<ObjectId> {
        if types.len() == 1 {
            return self.type_members[types[0] as usize].clone();
        }
        let mut v: Vec<ObjectId> = types
            .iter()
            .flat_map(|&t| self.type_members[t as usize].iter().copied())
            .collect();
        v.sort_unstable();
        v.dedup();
        v
    }

    /// Whether `object` may bind a parameter of these types.
    pub fn fits(&self, object: ObjectId, types: &[TypeId]) -> bool {
        let ot = self.objects[object as usize].ty;
        types.iter().any(|&t| self.domain.is_subtype(ot, t))
    }

    /// `(pred a b)`.
    pub fn atom_name(&self, a: &GroundAtom) -> String {
        let mut s = String::with_capacity(32);
        s.push('(');
        s.push_str(&self.domain.predicates[a.predicate as usize].name);
        for &o in &a.args {
            s.push(' ');
            s.push_str(&self.objects[o as usize].name);
        }
        s.push(')');
        s
    }

    /// `(action a b)`.
    pub fn action_name(&self, schema: usize, args: &[ObjectId]) -> String {
        let mut s = String::with_capacity(32);
        s.push('(');
        s.push_str(&self.domain.schemas[schema].name);
        for &o in args {
            s.push(' ');
            s.push_str(&self.objects[o as usize].name);
        }
        s.push(')');
        s
    }

    pub fn object_id(&self, name: &str) -> Option<ObjectId> {
        self.objects
            .iter()
            .position(|o| o.name == name)
            .map(|i| i as ObjectId)
    }
}

fn pos(src: &SourceFile, s: Span) -> String {
    let (l, c) = src.line_col(s.start as usize);
    format!("{}:{l}:{c}", src.name())
}
