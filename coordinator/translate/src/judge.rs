//! Judging a translation against the ground truth.
//!
//! **Equivalence** (as Planetarium does, up to renaming): two abstractions are equivalent when
//! a bijection between their declared objects, preserving types, maps the initial atoms of one
//! exactly onto the other's and the goal literals exactly onto the other's (as sets; domain
//! constants map to themselves). [`equivalence`] finds such a bijection by backtracking over
//! objects ordered most-constrained first, with candidates filtered by an occurrence signature
//! (how often an object appears at each argument position of each predicate, in init and in
//! goal) — exact, and instantaneous at the benchmark's sizes; a node cap makes any input safe.
//!
//! **Classes** ([`classify_plan`]): a plan the validator accepts on the *ground-truth* problem
//! (after renaming its objects through the bijection, when there is one) is a success; an
//! equivalent translation without such a plan is a planner failure (plan invalid); anything
//! else that checked is a semantic error.

use crate::error::OutcomeClass;
use plahx_core::abstraction::{Abstraction, Literal};
use plahx_core::pddl::LiftedTask;
use plahx_core::validate::validate_names;
use std::collections::{BTreeMap, BTreeSet, HashMap};

/// Backtracking nodes at most before equivalence is given up as unproven.
const MAX_NODES: usize = 200_000;

type Signature = BTreeMap<(bool, String, usize), usize>;

fn signatures(z: &Abstraction) -> HashMap<&str, Signature> {
    let mut s: HashMap<&str, Signature> = HashMap::new();
    for (section, lits) in [(false, &z.init), (true, &z.goal)] {
        for l in lits.iter() {
            for (i, a) in l.args.iter().enumerate() {
                let key = (
                    section,
                    format!("{}{}", if l.positive { "" } else { "not " }, l.predicate),
                    i,
                );
                *s.entry(a.as_str()).or_default().entry(key).or_default() += 1;
            }
        }
    }
    for o in &z.objects {
        s.entry(o.name.as_str()).or_default();
    }
    s
}

fn rename(l: &Literal, map: &HashMap<&str, &str>) -> Option<Literal> {
    let mut args = Vec::with_capacity(l.args.len());
    for a in &l.args {
        args.push(
            map.get(a.as_str())
                .copied()
                .unwrap_or(a.as_str())
                .to_string(),
        );
    }
    Some(Literal {
        positive: l.positive,
        predicate: l.predicate.clone(),
        args,
    })
}

struct Search<'a> {
    order: Vec<&'a str>,
    candidates: HashMap<&'a str, Vec<&'a str>>,
    /// For each object of `a`, the literals of `a` (section, literal) it occurs in.
    occurs: HashMap<&'a str, Vec<(bool, &'a Literal)>>,
    declared: BTreeSet<&'a str>,
    b_init: BTreeSet<Literal>,
    b_goal: BTreeSet<Literal>,
    map: HashMap<&'a str, &'a str>,
    used: BTreeSet<&'a str>,
    nodes: usize,
}

impl<'a> Search<'a> {
    fn consistent(&self, obj: &str) -> bool {
        self.occurs.get(obj).into_iter().flatten().all(|(goal, l)| {
            let complete = l
                .args
                .iter()
                .all(|x| self.map.contains_key(x.as_str()) || !self.declared.contains(x.as_str()));
            if !complete {
                return true;
            }
            let image = rename(l, &self.map).expect("rename never fails");
            if *goal {
                self.b_goal.contains(&image)
            } else {
                self.b_init.contains(&image)
            }
        })
    }

    fn run(&mut self, i: usize) -> bool {
        if i == self.order.len() {
            return true;
        }
        self.nodes += 1;
        if self.nodes > MAX_NODES {
            return false;
        }
        let obj = self.order[i];
        let cands = self.candidates[obj].clone();
        for c in cands {
            if self.used.contains(c) {
                continue;
            }
            self.map.insert(obj, c);
            self.used.insert(c);
            if self.consistent(obj) && self.run(i + 1) {
                return true;
            }
            self.map.remove(obj);
            self.used.remove(c);
        }
        false
    }
}

/// A type-preserving bijection from `a`'s objects to `b`'s under which init and goal coincide
/// (as sets), or `None`.
///
/// ```
/// use plahx_core::abstraction::{Abstraction, Literal, TypedObject};
/// use plahx_translate::judge::equivalence;
/// let z = |x: &str, y: &str| Abstraction {
///     objects: vec![TypedObject { name: x.into(), ty: "block".into() },
///                   TypedObject { name: y.into(), ty: "block".into() }],
///     init: vec![Literal::atom("on", &[x, y]), Literal::atom("clear", &[x])],
///     goal: vec![Literal::atom("on", &[y, x])],
/// };
/// let m = equivalence(&z("p", "q"), &z("b1", "b2")).unwrap();
/// assert_eq!(m["p"], "b1");
/// let mut other = z("b1", "b2");
/// other.goal = vec![Literal::atom("clear", &["b2"])];
/// assert!(equivalence(&z("p", "q"), &other).is_none());
/// ```
pub fn equivalence(a: &Abstraction, b: &Abstraction) -> Option<HashMap<String, String>> {
    let set = |v: &[Literal]| v.iter().cloned().collect::<BTreeSet<_>>();
    let (a_init, a_goal) = (set(&a.init), set(&a.goal));
    let (b_init, b_goal) = (set(&b.init), set(&b.goal));
    if a.objects.len() != b.objects.len()
        || a_init.len() != b_init.len()
        || a_goal.len() != b_goal.len()
    {
        return None;
    }
    let a_names: BTreeSet<&str> = a.objects.iter().map(|o| o.name.as_str()).collect();
    let b_names: BTreeSet<&str> = b.objects.iter().map(|o| o.name.as_str()).collect();
    if a_names.len() != a.objects.len() || b_names.len() != b.objects.len() {
        return None;
    }
    let (sa, sb) = (signatures(a), signatures(b));
    let mut candidates: HashMap<&str, Vec<&str>> = HashMap::new();
    for o in &a.objects {
        let c: Vec<&str> = b
            .objects
            .iter()
            .filter(|p| p.ty == o.ty && sb[p.name.as_str()] == sa[o.name.as_str()])
            .map(|p| p.name.as_str())
            .collect();
        if c.is_empty() {
            return None;
        }
        candidates.insert(o.name.as_str(), c);
    }
    let mut occurs: HashMap<&str, Vec<(bool, &Literal)>> = HashMap::new();
    for (goal, lits) in [(false, &a.init), (true, &a.goal)] {
        for l in lits.iter() {
            for x in &l.args {
                occurs.entry(x.as_str()).or_default().push((goal, l));
            }
        }
    }
    let mut order: Vec<&str> = a.objects.iter().map(|o| o.name.as_str()).collect();
    order.sort_by_key(|o| {
        (
            candidates[o].len(),
            std::cmp::Reverse(occurs.get(o).map_or(0, Vec::len)),
        )
    });
    let mut s = Search {
        order,
        candidates,
        occurs,
        declared: a_names,
        b_init,
        b_goal,
        map: HashMap::new(),
        used: BTreeSet::new(),
        nodes: 0,
    };
    if !s.run(0) {
        return None;
    }
    // Literals without declared objects (constants only) were never checked by `consistent`.
    let all_init = a_init
        .iter()
        .all(|l| s.b_init.contains(&rename(l, &s.map).unwrap()));
    let all_goal = a_goal
        .iter()
        .all(|l| s.b_goal.contains(&rename(l, &s.map).unwrap()));
    (all_init && all_goal).then(|| {
        s.map
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect()
    })
}

/// The plan's action names with objects renamed through `map` (`(stack p q)` → `(stack b1 b2)`).
pub fn rename_plan(plan: &[String], map: &HashMap<String, String>) -> Vec<String> {
    plan.iter()
        .map(|step| {
            let inner = step.trim().trim_start_matches('(').trim_end_matches(')');
            let mut words = inner.split_whitespace();
            let mut out = String::from("(");
            if let Some(name) = words.next() {
                out.push_str(name);
            }
            for w in words {
                out.push(' ');
                out.push_str(map.get(w).map(String::as_str).unwrap_or(w));
            }
            out.push(')');
            out
        })
        .collect()
}

/// The class of a checked translation whose plan (if any) is `plan`, against the ground truth.
pub fn classify_plan(
    translated: &Abstraction,
    truth: &Abstraction,
    truth_task: &LiftedTask,
    plan: Option<&[String]>,
) -> OutcomeClass {
    let map = equivalence(translated, truth);
    if let Some(plan) = plan {
        let renamed = match &map {
            Some(m) => rename_plan(plan, m),
            None => plan.to_vec(),
        };
        if validate_names(truth_task, &renamed).is_ok_and(|v| v.is_valid()) {
            return OutcomeClass::Success;
        }
    }
    if map.is_some() {
        OutcomeClass::PlanInvalid
    } else {
        OutcomeClass::SemanticError
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use plahx_core::abstraction::TypedObject;

    fn obj(n: &str, t: &str) -> TypedObject {
        TypedObject {
            name: n.into(),
            ty: t.into(),
        }
    }

    #[test]
    fn types_must_match() {
        let a = Abstraction {
            objects: vec![obj("x", "disk"), obj("y", "rod")],
            init: vec![Literal::atom("on", &["x", "y"])],
            goal: vec![],
        };
        let mut b = a.clone();
        b.objects = vec![obj("x", "rod"), obj("y", "disk")];
        // Renaming x↔y maps a onto this b …
        b.init = vec![Literal::atom("on", &["y", "x"])];
        assert!(equivalence(&a, &b).is_some());
        // … but not onto one whose disk sits under the rod.
        b.init = vec![Literal::atom("on", &["x", "y"])];
        assert!(equivalence(&a, &b).is_none());
        assert!(equivalence(&a, &a).is_some());
    }

    #[test]
    fn symmetric_tasks_need_backtracking() {
        // Three interchangeable blocks in init, distinguished only by the goal.
        let names = ["a", "b", "c"];
        let mk = |g: [&str; 2]| Abstraction {
            objects: names.iter().map(|n| obj(n, "block")).collect(),
            init: names.iter().map(|n| Literal::atom("clear", &[n])).collect(),
            goal: vec![Literal::atom("on", &g)],
        };
        let m = equivalence(&mk(["a", "b"]), &mk(["c", "a"])).unwrap();
        assert_eq!((m["a"].as_str(), m["b"].as_str()), ("c", "a"));
    }

    #[test]
    fn renamed_plans_keep_action_names() {
        let m: HashMap<String, String> = [("p".to_string(), "b1".to_string())].into();
        assert_eq!(
            rename_plan(&["(pick-up p)".into(), "(handempty)".into()], &m),
            vec!["(pick-up b1)", "(handempty)"]
        );
    }
}
