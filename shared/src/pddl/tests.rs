//! Front-end tests: every error kind with its message and exact `file:line:col`, every refused
//! construct with its position, the accepted dialect (case, comments, constants, type
//! hierarchies, `either`), and hostile input (deep nesting, binary, truncation, huge files).
//!
//! Positions are written out by hand, and [`assert_at`] also checks that the text found at
//! that line and column is the token the error is about, so a literal cannot drift from the
//! source it describes.

use super::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// A small typed STRIPS domain used as the base of most tests (line numbers matter).
const DOMAIN: &str = "\
(define (domain shop)
  (:requirements :strips :typing)
  (:types item place - object)
  (:predicates (at ?i - item ?p - place) (free ?p - place))
  (:action move
    :parameters (?i - item ?from ?to - place)
    :precondition (and (at ?i ?from) (free ?to))
    :effect (and (at ?i ?to) (not (at ?i ?from)) (free ?from) (not (free ?to)))))
";

const PROBLEM: &str = "\
(define (problem p1)
  (:domain shop)
  (:objects apple - item shelf cart - place)
  (:init (at apple shelf) (free cart))
  (:goal (at apple cart)))
";

fn domain_err(text: &str) -> Diagnostic {
    match parse_domain(&SourceFile::new("d.pddl", text)) {
        Ok(_) => panic!("the domain was accepted:\n{text}"),
        Err(e) => e,
    }
}

fn task(domain: &str, problem: &str) -> Result<(LiftedTask, Vec<Diagnostic>), Diagnostic> {
    parse_task(
        &SourceFile::new("d.pddl", domain),
        &SourceFile::new("p.pddl", problem),
    )
}

fn problem_err(problem: &str) -> Diagnostic {
    match task(DOMAIN, problem) {
        Ok(_) => panic!("the problem was accepted:\n{problem}"),
        Err(e) => e,
    }
}

/// Asserts the error's `file:line:col`, that the source text at that position starts with
/// `token`, that the message contains `message`, and that the rendered form shows the line.
#[track_caller]
fn assert_at(err: &Diagnostic, text: &str, position: &str, token: &str, message: &str) {
    assert_eq!(err.position(), position, "position of: {err}");
    let mut parts = position.rsplitn(3, ':');
    let col: usize = parts.next().unwrap().parse().unwrap();
    let line: usize = parts.next().unwrap().parse().unwrap();
    let line_text = text.lines().nth(line - 1).expect("line exists");
    let at: String = line_text.chars().skip(col - 1).collect();
    assert!(
        at.starts_with(token),
        "{position} points at `{at}`, expected `{token}`"
    );
    assert!(
        err.message.contains(message),
        "message `{}` lacks `{message}`",
        err.message
    );
    assert_eq!(err.severity, Severity::Error);
    let rendered = err.to_string();
    assert!(
        rendered.contains(line_text.trim_end()) || line_text.contains('\t'),
        "the snippet shows the line:\n{rendered}"
    );
    assert!(rendered.contains(&format!("--> {position}")), "{rendered}");
    assert!(rendered.contains('^'), "{rendered}");
}

/// `DOMAIN` with one substring replaced (which must occur exactly once).
fn edit(base: &str, from: &str, to: &str) -> String {
    assert_eq!(base.matches(from).count(), 1, "`{from}` must occur once");
    base.replacen(from, to, 1)
}

#[test]
fn the_base_task_is_accepted_without_warnings() {
    let (t, w) = task(DOMAIN, PROBLEM).unwrap();
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(t.objects.len(), 3);
    assert_eq!(t.domain.schemas[0].pre.len(), 2);
    assert_eq!(t.domain.schemas[0].add.len(), 2);
    assert_eq!(t.domain.schemas[0].del.len(), 2);
}

// ---------------------------------------------------------------- errors with positions

#[test]
fn unknown_predicate() {
    let text = edit(DOMAIN, "(free ?to))\n", "(fre ?to))\n");
    let e = domain_err(&text);
    assert_at(
        &e,
        &text,
        "d.pddl:7:39",
        "fre ?to",
        "unknown predicate `fre`",
    );
}

#[test]
fn wrong_arity_in_a_precondition_and_in_the_init() {
    let text = edit(DOMAIN, "(at ?i ?from) (free", "(at ?i) (free");
    let e = domain_err(&text);
    assert_at(
        &e,
        &text,
        "d.pddl:7:24",
        "(at ?i)",
        "wrong arity: `at` takes 2 argument(s), found 1",
    );
    let p = edit(PROBLEM, "(free cart)", "(free cart shelf)");
    let e = problem_err(&p);
    assert_at(
        &e,
        &p,
        "p.pddl:4:27",
        "(free cart shelf)",
        "wrong arity: `free` takes 1 argument(s), found 2",
    );
}

#[test]
fn unknown_object_constant_and_type() {
    let p = edit(PROBLEM, "(at apple cart)", "(at pear cart)");
    let e = problem_err(&p);
    assert_at(&e, &p, "p.pddl:5:14", "pear", "unknown object `pear`");

    let d = edit(DOMAIN, "(free ?to))\n", "(free home))\n");
    let e = domain_err(&d);
    assert_at(&e, &d, "d.pddl:7:44", "home", "unknown constant `home`");

    let d = edit(DOMAIN, "?from ?to - place)", "?from ?to - plac)");
    let e = domain_err(&d);
    assert_at(&e, &d, "d.pddl:6:40", "plac", "unknown type `plac`");

    let p = edit(PROBLEM, "apple - item", "apple - fruit");
    let e = problem_err(&p);
    assert_at(&e, &p, "p.pddl:3:21", "fruit", "unknown type `fruit`");
}

#[test]
fn undeclared_parameter() {
    let d = edit(DOMAIN, "(free ?to))\n", "(free ?into))\n");
    let e = domain_err(&d);
    assert_at(
        &e,
        &d,
        "d.pddl:7:44",
        "?into",
        "undeclared parameter `?into`",
    );
    // A variable in a problem is an error too.
    let p = edit(PROBLEM, "(free cart)", "(free ?c)");
    let e = problem_err(&p);
    assert_at(
        &e,
        &p,
        "p.pddl:4:33",
        "?c",
        "variable `?c` outside any action",
    );
}

#[test]
fn duplicate_definitions() {
    let cases: &[(&str, &str, &str, &str, &str)] = &[
        (
            "(:types item place - object)",
            "(:types item place item - object)",
            "d.pddl:3:22",
            "item",
            "duplicate type `item`",
        ),
        (
            "(free ?p - place))",
            "(free ?p - place) (free ?q - place))",
            "d.pddl:4:61",
            "free ?q",
            "duplicate predicate `free`",
        ),
        (
            "(?i - item ?from ?to - place)",
            "(?i - item ?from ?i - place)",
            "d.pddl:6:34",
            "?i - place",
            "duplicate parameter `?i`",
        ),
        (
            "(:types item place - object)",
            "(:types item place - object)\n  (:types shelf)",
            "d.pddl:4:3",
            "(:types shelf)",
            "duplicate `:types` section",
        ),
        (
            "(:action move\n",
            "(:action move :parameters () :effect (and))\n  (:action move\n",
            "d.pddl:6:12",
            "move",
            "duplicate action `move`",
        ),
    ];
    for (from, to, pos, token, msg) in cases {
        let d = edit(DOMAIN, from, to);
        let e = domain_err(&d);
        assert_at(&e, &d, pos, token, msg);
    }
    let d = edit(DOMAIN, "(:types", "(:constants home - place)\n  (:types");
    let d = edit(&d, "home - place)", "home depot home - place)");
    let e = domain_err(&d);
    assert_at(
        &e,
        &d,
        "d.pddl:3:26",
        "home - place",
        "duplicate constant `home`",
    );

    let p = edit(PROBLEM, "shelf cart - place", "shelf cart shelf - place");
    let e = problem_err(&p);
    assert_at(
        &e,
        &p,
        "p.pddl:3:37",
        "shelf - place",
        "duplicate object `shelf`",
    );
    // The note says where the first declaration of a type was.
    let d = edit(
        DOMAIN,
        "(:types item place - object)",
        "(:types item place item - object)",
    );
    let e = domain_err(&d);
    assert!(e.notes.iter().any(|n| n.contains("d.pddl:3:11")), "{e}");
}

#[test]
fn problem_naming_another_domain() {
    let p = edit(PROBLEM, "(:domain shop)", "(:domain shops)");
    let e = problem_err(&p);
    assert_at(
        &e,
        &p,
        "p.pddl:2:12",
        "shops",
        "the problem is for domain `shops`, but the domain file defines `shop`",
    );
}

#[test]
fn atom_both_added_and_deleted() {
    let d = edit(
        DOMAIN,
        "(free ?from) (not (free ?to))",
        "(free ?to) (not (free ?to))",
    );
    let e = domain_err(&d);
    assert_at(
        &e,
        &d,
        "d.pddl:8:50",
        "(free ?to) (not",
        "this atom is both added and deleted by the same action",
    );
    assert!(e.notes.iter().any(|n| n.contains("d.pddl:8:61")), "{e}");
}

#[test]
fn syntax_errors_name_their_position() {
    let e = domain_err("(define (domain d)\n  (:predicates (p ?x)\n");
    assert_at(
        &e,
        "(define (domain d)\n  (:predicates (p ?x)\n",
        "d.pddl:2:3",
        "(:predicates",
        "never closed",
    );
    let t = "(define (domain d))\n)";
    assert_at(&domain_err(t), t, "d.pddl:2:1", ")", "unexpected `)`");
    let t = "(define (domain d))\n(extra)";
    assert_at(
        &domain_err(t),
        t,
        "d.pddl:2:1",
        "(extra)",
        "unexpected text after",
    );
    let t = "(define (domain d) (:requirements :strips :teleport))";
    assert_at(
        &domain_err(t),
        t,
        "d.pddl:1:43",
        ":teleport",
        "unknown requirement `:teleport`",
    );
    let t = "(define (domain d)\n  (:predicates (p ?x))\n  (:action a :parameters (?x) :effect (p ?x) :cost 1))";
    assert_at(
        &domain_err(t),
        t,
        "d.pddl:3:46",
        ":cost",
        "unknown action key `:cost`",
    );
    let t = "(define (domain d)\n  (:predicates (p ?x))\n  (:action a :parameters (?x) :effect ((p ?x))))";
    assert_at(
        &domain_err(t),
        t,
        "d.pddl:3:40",
        "(p ?x)",
        "cannot start with a list",
    );
    let e = domain_err("  ; only a comment\n");
    assert!(e.message.contains("empty file"), "{e}");
    let t = "(define (problem p) (:domain shop) (:objects a - item)\n  (:init (at a))\n)";
    let e = task(DOMAIN, t).unwrap_err();
    assert!(e.message.contains("no `(:goal"), "{e}");
    // The missing separator space of PDDLGym's easygripper.
    let t = "(define (domain d)\n  (:types ball)\n  (:predicates (p ?x - ball))\n  (:action a :parameters (?x -ball) :effect (p ?x)))";
    assert_at(
        &domain_err(t),
        t,
        "d.pddl:4:30",
        "-ball",
        "`-ball` is one word: write `- ball`",
    );
}

// ------------------------------------------------------------- unsupported constructs

#[test]
fn unsupported_constructs_are_refused_at_their_position() {
    let cases: &[(&str, &str, &str, &str, &str)] = &[
        (
            "(free ?from) (not (free ?to))",
            "(when (free ?from) (free ?to)) (not (free ?to))",
            "d.pddl:8:50",
            "(when",
            "when (conditional effect)",
        ),
        (
            "(free ?from) (not (free ?to))",
            "(forall (?p - place) (free ?p))",
            "d.pddl:8:50",
            "(forall",
            "forall (universal effect)",
        ),
        (
            "(and (at ?i ?from) (free ?to))",
            "(and (at ?i ?from) (forall (?p - place) (free ?p)))",
            "d.pddl:7:38",
            "(forall",
            "unsupported construct `forall`",
        ),
        (
            "(and (at ?i ?from) (free ?to))",
            "(and (at ?i ?from) (exists (?p - place) (free ?p)))",
            "d.pddl:7:38",
            "(exists",
            "unsupported construct `exists`",
        ),
        (
            "(and (at ?i ?from) (free ?to))",
            "(or (at ?i ?from) (free ?to))",
            "d.pddl:7:19",
            "(or",
            "unsupported construct `or`",
        ),
        (
            "(and (at ?i ?from) (free ?to))",
            "(imply (at ?i ?from) (free ?to))",
            "d.pddl:7:19",
            "(imply",
            "unsupported construct `imply`",
        ),
        (
            "(and (at ?i ?from) (free ?to))",
            "(not (and (at ?i ?from) (free ?to)))",
            "d.pddl:7:24",
            "(and",
            "negation of a compound formula",
        ),
        (
            "(free ?from) (not (free ?to))",
            "(increase (total-cost) 1) (not (free ?to))",
            "d.pddl:8:50",
            "(increase",
            "increase (numeric effect / action costs)",
        ),
        (
            "(and (at ?i ?from) (free ?to))",
            "(and (at ?i ?from) (> (fuel) 1))",
            "d.pddl:7:38",
            "(> (fuel)",
            "numeric comparison",
        ),
        (
            "  (:action move",
            "  (:functions (fuel))\n  (:action move",
            "d.pddl:5:3",
            "(:functions",
            ":functions (numeric fluents)",
        ),
        (
            "  (:action move",
            "  (:durative-action fly :parameters () :duration (= ?duration 1))\n  (:action move",
            "d.pddl:5:3",
            "(:durative-action",
            ":durative-action (temporal planning)",
        ),
        (
            "  (:action move",
            "  (:derived (busy ?p - place) (not (free ?p)))\n  (:action move",
            "d.pddl:5:3",
            "(:derived",
            ":derived (derived predicates)",
        ),
        (
            ":strips :typing)",
            ":strips :typing :action-costs)",
            "d.pddl:2:34",
            ":action-costs",
            "unsupported requirement `:action-costs`",
        ),
        (
            ":strips :typing)",
            ":strips :typing :conditional-effects)",
            "d.pddl:2:34",
            ":conditional-effects",
            "unsupported requirement `:conditional-effects`",
        ),
    ];
    for (from, to, pos, token, msg) in cases {
        let d = edit(DOMAIN, from, to);
        let e = domain_err(&d);
        assert_at(&e, &d, pos, token, msg);
        // The message itself names the position too (useful when only the message is shown).
        if e.message.starts_with("unsupported") {
            assert!(e.message.contains(&format!("at {pos}")), "{e}");
        }
    }
    // Problem-side refusals: numeric initial values, metrics, disjunctive goals.
    let cases: &[(&str, &str, &str, &str, &str)] = &[
        (
            "(free cart))",
            "(free cart) (= (total-cost) 0))",
            "p.pddl:4:39",
            "(= (total-cost)",
            "(= …) numeric initial value",
        ),
        (
            "(:goal (at apple cart)))",
            "(:goal (at apple cart))\n  (:metric minimize (total-cost)))",
            "p.pddl:6:3",
            "(:metric",
            ":metric",
        ),
        (
            "(:goal (at apple cart))",
            "(:goal (or (at apple cart) (at apple shelf)))",
            "p.pddl:5:10",
            "(or",
            "unsupported construct `or`",
        ),
    ];
    for (from, to, pos, token, msg) in cases {
        let p = edit(PROBLEM, from, to);
        let e = problem_err(&p);
        assert_at(&e, &p, pos, token, msg);
    }
}

// -------------------------------------------------------------------- accepted dialect

#[test]
fn names_are_case_insensitive() {
    let d = DOMAIN
        .replace("define", "DEFINE")
        .replace("(at ?i ?from)", "(At ?I ?From)")
        .replace(":precondition", ":PRECONDITION")
        .replace("(free ?to))", "(FREE ?TO))");
    let p = PROBLEM
        .replace("(:domain shop)", "(:DOMAIN SHOP)")
        .replace("(at apple cart)", "(AT Apple CART)");
    let (t, _) = task(&d, &p).unwrap();
    assert_eq!(t.domain.name, "shop");
    assert_eq!(t.atom_name(&t.goal_pos[0]), "(at apple cart)");
    let s = &t.domain.schemas[0];
    assert_eq!(s.pre.len(), 2, "the two spellings are one predicate each");
}

#[test]
fn comments_are_ignored_anywhere() {
    let d = format!(
        "; leading comment with (parentheses\n{}",
        DOMAIN
            .replace("(:types item", "; a whole-line comment )))\n  (:types item")
            .replace("(free ?to))\n", "(free ?to)) ; trailing (comment\n")
    );
    let p = format!("{PROBLEM}; final comment without newline");
    let (t, w) = task(&d, &p).unwrap();
    assert!(w.is_empty());
    assert_eq!(t.domain.schemas[0].pre.len(), 2);
    // Positions still count the comment lines.
    let bad = d.replace("(free ?to)) ;", "(fre ?to)) ;");
    let e = domain_err(&bad);
    assert_at(&e, &bad, "d.pddl:9:39", "fre", "unknown predicate");
}

#[test]
fn constants_come_first_and_can_be_used_by_schemas_and_problems() {
    let d = edit(
        DOMAIN,
        "  (:predicates",
        "  (:constants home - place)\n  (:predicates",
    );
    let d = edit(&d, "(free ?from) (not", "(free ?from) (free home) (not");
    let p = edit(PROBLEM, "(free cart)", "(free cart) (free home)");
    let (t, w) = task(&d, &p).unwrap();
    assert!(w.is_empty(), "{w:?}");
    assert_eq!(t.objects[0].name, "home");
    assert_eq!(t.object_id("home"), Some(0));
    assert_eq!(t.objects.len(), 4);
    let s = &t.domain.schemas[0];
    assert!(s.add.iter().any(|a| a.args == vec![Arg::Object(0)]));
    assert!(t.init.iter().any(|a| t.atom_name(a) == "(free home)"));
    // A problem that repeats a constant with the same type is warned about, not refused.
    let p2 = edit(&p, "shelf cart - place", "shelf cart home - place");
    let (t2, w2) = task(&d, &p2).unwrap();
    assert_eq!(t2.objects.len(), 4);
    assert!(
        w2[0].message.contains("repeats a domain constant"),
        "{w2:?}"
    );
    assert_eq!(w2[0].position(), "p.pddl:3:37");
}

#[test]
fn type_hierarchies_and_either() {
    let d = "\
(define (domain zoo)
  (:requirements :strips :typing)
  (:types cat dog - mammal mammal bird - animal pen)
  (:predicates (in ?a - animal ?p - pen) (fed ?a - (either mammal bird)) (loud ?d - dog))
  (:action feed
    :parameters (?a - (either cat bird) ?p - pen)
    :precondition (in ?a ?p)
    :effect (fed ?a)))
";
    let p = "\
(define (problem z) (:domain zoo)
  (:objects tom - cat rex - dog tweety - bird p1 - pen thing)
  (:init (in tom p1) (in rex p1) (in tweety p1))
  (:goal (and (fed tom) (fed tweety))))
";
    let (t, w) = task(d, p).unwrap();
    assert!(w.is_empty(), "{w:?}");
    let ty = |n: &str| t.domain.types.iter().position(|x| x.name == n).unwrap() as TypeId;
    assert!(t.domain.is_subtype(ty("cat"), ty("animal")));
    assert!(t.domain.is_subtype(ty("dog"), ty("mammal")));
    assert!(!t.domain.is_subtype(ty("bird"), ty("mammal")));
    assert!(!t.domain.is_subtype(ty("animal"), ty("cat")));
    // `animal`'s members include every subtype's objects; `object` holds everything.
    let names = |ids: &[ObjectId]| {
        ids.iter()
            .map(|&o| t.objects[o as usize].name.as_str())
            .collect::<Vec<_>>()
    };
    assert_eq!(
        names(&t.type_members[ty("animal") as usize]),
        ["tom", "rex", "tweety"]
    );
    assert_eq!(t.type_members[0].len(), 5);
    // `either` on a parameter: cats and birds, not dogs.
    let s = &t.domain.schemas[0];
    assert_eq!(names(&t.candidates(&s.params[0].types)), ["tom", "tweety"]);
    assert!(!t.fits(t.object_id("rex").unwrap(), &s.params[0].types));
    // A fact whose object has the wrong type is warned about, at the object.
    let p_bad = p.replace("(in tweety p1))", "(in tweety p1) (loud tom))");
    let (_, w) = task(d, &p_bad).unwrap();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].message.contains("`tom` is of type `cat`"), "{w:?}");
    assert_eq!(w[0].position(), "p.pddl:3:55");
    // Cycles and self-parents are refused.
    let cyc = d.replace("bird - animal pen)", "bird - animal pen animal - cat)");
    let e = domain_err(&cyc);
    assert!(e.message.contains("cycle"), "{e}");
    let selfp = d.replace("bird - animal pen)", "bird - animal pen - pen)");
    assert!(domain_err(&selfp).message.contains("its own parent"));
}

#[test]
fn undeclared_negative_preconditions_are_accepted_with_a_warning() {
    let d = edit(DOMAIN, "(free ?to))\n", "(free ?to) (not (at ?i ?to)))\n");
    let (t, w) = task(&d, PROBLEM).unwrap();
    assert_eq!(t.domain.schemas[0].pre_neg.len(), 1);
    assert_eq!(w.len(), 1);
    assert_eq!(w[0].severity, Severity::Warning);
    assert!(w[0].message.contains("negative precondition"), "{w:?}");
    assert_eq!(w[0].position(), "d.pddl:7:49");
    // Declared: no warning.
    let d2 = edit(
        &d,
        ":strips :typing)",
        ":strips :typing :negative-preconditions)",
    );
    assert!(task(&d2, PROBLEM).unwrap().1.is_empty());
}

// ------------------------------------------------------------------------ hostile input

#[test]
fn deeply_nested_input_is_an_error_not_a_stack_overflow() {
    let text = "(".repeat(100_000) + &")".repeat(100_000);
    let e = domain_err(&text);
    assert!(e.message.contains("nested deeper"), "{e}");
    assert_eq!(e.position(), format!("d.pddl:1:{}", sexpr::MAX_DEPTH + 1));
    // Just under the limit, inside a real domain: the recursive passes cope.
    let depth = sexpr::MAX_DEPTH - 8;
    let nested = "(and ".repeat(depth) + "(free ?to)" + &")".repeat(depth);
    let d = edit(DOMAIN, "(and (at ?i ?from) (free ?to))", &nested);
    let (t, _) = task(&d, PROBLEM).unwrap();
    assert_eq!(t.domain.schemas[0].pre.len(), 1);
    let nots = "(not ".repeat(depth) + "(free ?to)" + &")".repeat(depth);
    let d = edit(DOMAIN, "(and (at ?i ?from) (free ?to))", &nots);
    assert!(parse_domain(&SourceFile::new("d.pddl", d)).is_err());
}

#[test]
fn a_megabyte_of_open_parentheses() {
    let e = domain_err(&"(".repeat(1 << 20));
    assert!(e.message.contains("nested deeper"), "{e}");
    let e = domain_err(&")".repeat(1 << 20));
    assert_eq!(e.position(), "d.pddl:1:1");
    // Wide rather than deep: a million atoms in one list is read, then refused by shape.
    let wide = format!("(define {})", "x ".repeat(500_000));
    let e = domain_err(&wide);
    assert!(e.message.contains("(domain NAME)"), "{e}");
}

#[test]
fn binary_input_is_refused_at_the_first_bad_byte() {
    let mut bytes = b"(define (domain d)\n  (:predicates (p".to_vec();
    bytes.extend([0xff, 0xfe, 0x00, 0x81]);
    let e = SourceFile::from_bytes("bin.pddl", bytes).unwrap_err();
    assert_eq!(e.position(), "bin.pddl:2:18");
    assert!(e.message.contains("not UTF-8"), "{e}");
    // Control characters in otherwise valid UTF-8.
    let e = domain_err("(define (domain d)\n  (:predicates (p\u{0}q)))");
    assert_eq!(e.position(), "d.pddl:2:18");
    assert!(e.message.contains("control character U+0000"), "{e}");
}

#[test]
fn random_bytes_never_panic() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for _ in 0..300 {
        let len = rng.gen_range(0..2000);
        let bytes: Vec<u8> = (0..len).map(|_| rng.gen()).collect();
        if let Ok(src) = SourceFile::from_bytes("r.pddl", bytes) {
            let _ = parse_domain(&src);
            let _ = parse_problem_ast(&src);
        }
    }
    // Random PDDL-alphabet soup reaches the parser and the checker, not only the decoder.
    const ALPHABET: &[&str] = &[
        "(",
        ")",
        "(",
        ")",
        " ",
        "\n",
        "?x",
        "?y",
        "-",
        "define",
        "domain",
        "problem",
        "d",
        ":requirements",
        ":strips",
        ":typing",
        ":types",
        ":predicates",
        ":action",
        ":parameters",
        ":precondition",
        ":effect",
        ":objects",
        ":init",
        ":goal",
        ":domain",
        ":constants",
        "and",
        "not",
        "=",
        "either",
        "forall",
        "when",
        "p",
        "q",
        "t",
        "object",
        "a",
        "b",
        ";",
        "é",
    ];
    for _ in 0..3000 {
        let n = rng.gen_range(1..120);
        let text: String = (0..n)
            .map(|_| ALPHABET[rng.gen_range(0..ALPHABET.len())])
            .collect::<Vec<_>>()
            .join(" ");
        let src = SourceFile::new("soup.pddl", text);
        let _ = parse_domain(&src);
        let _ = parse_task(&SourceFile::new("d.pddl", DOMAIN), &src);
        let _ = parse_abstraction_ast(&src, "shop");
    }
}

#[test]
fn every_truncation_and_token_mutation_of_a_valid_task_is_handled() {
    // Every prefix (a truncated file) of the domain and of the problem.
    for cut in 0..DOMAIN.len() {
        if DOMAIN.is_char_boundary(cut) {
            let r = parse_domain(&SourceFile::new("d.pddl", &DOMAIN[..cut]));
            if cut + 2 < DOMAIN.trim_end().len() {
                assert!(r.is_err(), "a domain cut at byte {cut} was accepted");
            }
        }
    }
    for cut in 0..PROBLEM.len() {
        let r = task(DOMAIN, &PROBLEM[..cut]);
        if cut + 2 < PROBLEM.trim_end().len() {
            assert!(r.is_err(), "a problem cut at byte {cut} was accepted");
        }
    }
    // Token mutations: drop, duplicate or swap whitespace-separated words.
    let words: Vec<&str> = DOMAIN.split_whitespace().collect();
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for _ in 0..2000 {
        let mut w = words.clone();
        for _ in 0..rng.gen_range(1..4) {
            let i = rng.gen_range(0..w.len());
            match rng.gen_range(0..3) {
                0 => {
                    w.remove(i);
                }
                1 => w.insert(i, words[rng.gen_range(0..words.len())]),
                _ => {
                    let j = rng.gen_range(0..w.len());
                    w.swap(i, j);
                }
            }
        }
        let text = w.join(" ");
        let _ = task(&text, PROBLEM);
    }
}
