//! The front end against every benchmark PDDL file in `../shared/benchmarks`: IPC (Fast
//! Downward's benchmark set and the classical Hanoi), PDDLGym and PlanBench.
//!
//! Each problem is parsed against its own domain with [`plahx_core::pddl::parse_task`] (an IPC
//! directory holds `domain.pddl`; PDDLGym keeps the problems of `NAME.pddl` in `NAME/` and
//! `NAME_test/`; PlanBench has one `generated_domain.pddl` above its instance folders), inside
//! `catch_unwind`, and the test prints what it refuses and why. Every task that parses is then
//! grounded, also under `catch_unwind`. The files are read from `../shared` at test time only
//! (the IPC files carry no licence and are never copied into the repository).

use crate::common;
use plahx_core::ground::ground;
use plahx_core::pddl::{parse_domain, parse_task, Diagnostic, LiftedTask, SourceFile};
use std::collections::BTreeMap;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};

/// One problem file and the domain it is parsed against.
struct Pair {
    set: &'static str,
    domain: PathBuf,
    problem: PathBuf,
}

/// What the front end made of one file or pair.
enum Outcome<T> {
    Accepted(T, Vec<Diagnostic>),
    Refused(Diagnostic),
    Panicked(String),
}

fn pddl_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "pddl"))
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn subdirs(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| p.is_dir())
                .collect()
        })
        .unwrap_or_default();
    v.sort();
    v
}

fn walk_dirs(dir: &Path, out: &mut Vec<PathBuf>) {
    out.push(dir.to_path_buf());
    for d in subdirs(dir) {
        walk_dirs(&d, out);
    }
}

fn is_domain_name(p: &Path) -> bool {
    p.file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.contains("domain"))
}

/// Every (domain, problem) pair of the three sets, and every `.pddl` file that belongs to no
/// pair (so a layout change cannot silently shrink the corpus).
fn collect(shared: &Path) -> (Vec<(&'static str, PathBuf)>, Vec<Pair>, Vec<PathBuf>) {
    let bench = shared.join("benchmarks");
    let mut domains = Vec::new();
    let mut pairs = Vec::new();
    let mut orphans = Vec::new();

    // IPC and PlanBench: a problem's domain is the nearest `domain.pddl` /
    // `generated_domain.pddl` in its folder or an ancestor folder within the set.
    for (set, root) in [
        ("ipc", bench.join("ipc")),
        ("planbench", bench.join("planbench")),
    ] {
        let mut dirs = Vec::new();
        walk_dirs(&root, &mut dirs);
        for dir in dirs {
            let files = pddl_files(&dir);
            for f in &files {
                if is_domain_name(f) {
                    domains.push((set, f.clone()));
                    continue;
                }
                let mut up = Some(dir.as_path());
                let mut domain = None;
                while let Some(d) = up {
                    if !d.starts_with(&root) {
                        break;
                    }
                    let found = pddl_files(d).into_iter().find(|p| is_domain_name(p));
                    if found.is_some() {
                        domain = found;
                        break;
                    }
                    up = d.parent();
                }
                match domain {
                    Some(domain) => pairs.push(Pair {
                        set,
                        domain,
                        problem: f.clone(),
                    }),
                    None => orphans.push(f.clone()),
                }
            }
        }
    }

    // PDDLGym: `pddl/NAME.pddl` with problems in `pddl/NAME/` and `pddl/NAME_test/`.
    let gym = bench.join("pddlgym").join("pddl");
    let gym_domains = pddl_files(&gym);
    for d in &gym_domains {
        domains.push(("pddlgym", d.clone()));
    }
    for dir in subdirs(&gym) {
        let name = dir.file_name().unwrap().to_string_lossy().into_owned();
        let domain = gym_domains.iter().find(|d| {
            let stem = d.file_stem().unwrap().to_string_lossy();
            name == stem || name == format!("{stem}_test")
        });
        for f in pddl_files(&dir) {
            match domain {
                Some(d) => pairs.push(Pair {
                    set: "pddlgym",
                    domain: d.clone(),
                    problem: f,
                }),
                None => orphans.push(f),
            }
        }
    }
    (domains, pairs, orphans)
}

fn panic_message(p: Box<dyn std::any::Any + Send>) -> String {
    p.downcast_ref::<&str>()
        .map(|s| s.to_string())
        .or_else(|| p.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(non-string panic)".into())
}

fn parse_pair(p: &Pair) -> Outcome<LiftedTask> {
    let r = catch_unwind(AssertUnwindSafe(|| {
        let d = SourceFile::read(&p.domain)?;
        let q = SourceFile::read(&p.problem)?;
        parse_task(&d, &q)
    }));
    match r {
        Ok(Ok((t, w))) => Outcome::Accepted(t, w),
        Ok(Err(d)) => Outcome::Refused(d),
        Err(e) => Outcome::Panicked(panic_message(e)),
    }
}

fn rel(shared: &Path, p: &Path) -> String {
    p.strip_prefix(shared).unwrap_or(p).display().to_string()
}

/// The first line of a diagnostic's message with its position: the "why" of a refusal.
fn reason(d: &Diagnostic) -> String {
    match &d.location {
        Some(l) => format!("{}:{}: {}", l.line, l.column, d.message),
        None => d.message.clone(),
    }
}

#[test]
fn every_benchmark_file_parses_or_is_refused_with_a_reason() {
    let Some(shared) = common::shared_dir() else {
        common::skip("../shared is absent: no benchmark corpus to parse");
        return;
    };
    let (domains, pairs, orphans) = collect(&shared);

    // Domains alone.
    let mut panics = Vec::new();
    let mut refused_domains = Vec::new();
    for (set, d) in &domains {
        let r = catch_unwind(AssertUnwindSafe(|| {
            SourceFile::read(d).and_then(|s| parse_domain(&s))
        }));
        match r {
            Ok(Ok(_)) => {}
            Ok(Err(e)) => {
                refused_domains.push(format!("{set} {}: {}", rel(&shared, d), reason(&e)))
            }
            Err(e) => panics.push(format!("{}: {}", rel(&shared, d), panic_message(e))),
        }
    }

    // Problems against their domains.
    let mut per_set: BTreeMap<&str, (usize, usize)> = BTreeMap::new();
    let mut refusals: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut warning_kinds: BTreeMap<String, usize> = BTreeMap::new();
    let mut rearrangement_warned = 0;
    let mut rearrangement_total = 0;
    let mut accepted: Vec<(&Pair, LiftedTask)> = Vec::new();
    for p in &pairs {
        let entry = per_set.entry(p.set).or_default();
        let is_rearrangement = p.domain.ends_with("rearrangement.pddl");
        rearrangement_total += usize::from(is_rearrangement);
        match parse_pair(p) {
            Outcome::Accepted(t, warnings) => {
                entry.0 += 1;
                for w in &warnings {
                    *warning_kinds.entry(w.message.clone()).or_default() += 1;
                }
                if is_rearrangement
                    && warnings
                        .iter()
                        .any(|w| w.message.contains("negative precondition"))
                {
                    rearrangement_warned += 1;
                }
                accepted.push((p, t));
            }
            Outcome::Refused(d) => {
                entry.1 += 1;
                refusals.entry(d.message.clone()).or_default().push(format!(
                    "{} ({})",
                    rel(&shared, &p.problem),
                    reason(&d)
                ));
            }
            Outcome::Panicked(m) => {
                panics.push(format!("{}: {m}", rel(&shared, &p.problem)));
            }
        }
    }

    eprintln!(
        "corpus: {} domain files, {} problems",
        domains.len(),
        pairs.len()
    );
    for (set, (ok, no)) in &per_set {
        eprintln!("  {set:<10} parsed {ok:>4}  refused {no:>4}");
    }
    for d in &refused_domains {
        eprintln!("  refused domain {d}");
    }
    for (why, files) in &refusals {
        eprintln!("  refused {} problem(s): {why}", files.len());
        for f in files.iter().take(3) {
            eprintln!("      e.g. {f}");
        }
    }
    for (w, n) in &warning_kinds {
        eprintln!("  warning x{n}: {w}");
    }
    for o in &orphans {
        eprintln!("  no domain found for {}", rel(&shared, o));
    }

    assert!(
        panics.is_empty(),
        "the front end panicked:\n{}",
        panics.join("\n")
    );
    // The layout is as documented: every set is present and no problem lacks a domain.
    for set in ["ipc", "pddlgym", "planbench"] {
        assert!(
            per_set.get(set).is_some_and(|c| c.0 + c.1 > 0),
            "no {set} problems found under {}",
            shared.display()
        );
    }
    assert!(orphans.is_empty(), "problems without a domain: {orphans:?}");
    // One known refusal: PDDLGym's easygripper writes `?obj -ball` (line 27), which reads as
    // the single word `-ball`; Fast Downward's translator refuses it as well ("Expected a
    // variable … Got: -ball"). Every other domain is plain STRIPS and must be accepted.
    for d in &refused_domains {
        assert!(
            d.contains("easygripper.pddl") && d.contains("27:27") && d.contains("`-ball`"),
            "unexpected domain refusal: {d}"
        );
    }
    for (why, files) in &refusals {
        assert!(
            why.contains("`-ball`") && files.iter().all(|f| f.contains("easygripper")),
            "unexpected refusal `{why}` of {files:#?}"
        );
    }
    for set in ["ipc", "planbench"] {
        let refused: Vec<&String> = refusals
            .values()
            .flatten()
            .filter(|f| f.starts_with(&format!("benchmarks/{set}")))
            .collect();
        assert!(refused.is_empty(), "{set} problems refused: {refused:#?}");
    }
    // PDDLGym's rearrangement uses `(not (isrobot ?obj))` without `:negative-preconditions`:
    // accepted, with a warning on every one of its problems.
    assert!(rearrangement_total > 0, "no rearrangement problems found");
    assert_eq!(
        rearrangement_warned, rearrangement_total,
        "every rearrangement problem parses with a negative-precondition warning"
    );

    // Ground what parsed: every PDDLGym and PlanBench task, and the five smallest problem
    // files of each IPC folder (the largest IPC tasks take minutes in a debug build). No
    // panic, and every fact index is in range.
    let mut ipc_sizes: BTreeMap<PathBuf, Vec<u64>> = BTreeMap::new();
    for (p, _) in &accepted {
        if p.set == "ipc" {
            let size = std::fs::metadata(&p.problem).map(|m| m.len()).unwrap_or(0);
            ipc_sizes
                .entry(p.problem.parent().unwrap().to_path_buf())
                .or_default()
                .push(size);
        }
    }
    for v in ipc_sizes.values_mut() {
        v.sort_unstable();
    }
    let sampled = |p: &Pair| {
        if p.set != "ipc" {
            return true;
        }
        let size = std::fs::metadata(&p.problem).map(|m| m.len()).unwrap_or(0);
        let sizes = &ipc_sizes[p.problem.parent().unwrap()];
        size <= sizes[sizes.len().min(5) - 1]
    };
    let mut ground_panics = Vec::new();
    let mut grounded = 0;
    let mut proved_unsolvable = Vec::new();
    for (p, task) in accepted.iter().filter(|(p, _)| sampled(p)) {
        match catch_unwind(AssertUnwindSafe(|| ground(task))) {
            Ok(g) => {
                grounded += 1;
                if let Some(why) = &g.unsolvable {
                    proved_unsolvable.push(format!("{}: {why}", rel(&shared, &p.problem)));
                }
                assert!(
                    g.init.iter().all(|&f| (f as usize) < g.facts.len())
                        && g.goal.iter().all(|&f| (f as usize) < g.facts.len()),
                    "{}: fact index out of range",
                    rel(&shared, &p.problem)
                );
            }
            Err(e) => ground_panics.push(format!(
                "{}: {}",
                rel(&shared, &p.problem),
                panic_message(e)
            )),
        }
    }
    eprintln!(
        "grounded {grounded} task(s), {} proved unsolvable by grounding",
        proved_unsolvable.len()
    );
    for u in &proved_unsolvable {
        eprintln!("  {u}");
    }
    assert!(
        ground_panics.is_empty(),
        "grounding panicked:\n{}",
        ground_panics.join("\n")
    );
}
