//! Crate-level tests: the embedded domains, the importer on the bundled SayCanPay samples
//! (`testdata/`, so they run without `../shared`), the generator's determinism and ranges, and
//! the parsers' tolerance of the variations the peer data shows (and some it does not).

use crate::generate::{generate, stats, task_spans, GenerateOptions};
use crate::import::{import_file, ImportSummary};
use crate::measure::{measure, task_of};
use crate::{grippers, Domain};
use plahx_core::pddl::{SourceFile, Span};

const BABYAI: &str = include_str!("../testdata/saycanpay/babyai-pickup/sample.txt");
const BOWLS: &str = include_str!("../testdata/saycanpay/ravens-put-block-in-bowl/sample.txt");
const HANOI: &str = include_str!("../testdata/saycanpay/ravens-towers-of-hanoi-seq/sample.txt");

/// Parses `[Goal] …\n[Initial State] …` text with a domain's parser.
fn parse(
    domain: Domain,
    text: &str,
) -> Result<Box<dyn crate::Scene>, plahx_core::pddl::Diagnostic> {
    let src = SourceFile::new("task.txt", text);
    let (g, i) = task_spans(text).expect("tagged text");
    domain.parse(&src, g, i)
}

#[test]
fn embedded_domains_parse_and_explain_themselves() {
    for d in Domain::ALL {
        let m = d.model();
        assert_eq!(m.name, d.name());
        assert!(
            d.pddl().starts_with("; PLAHX benchmark domain"),
            "{d} has no header comment"
        );
        assert!(
            d.pddl().contains("; Predicates"),
            "{d} does not explain its predicates"
        );
        assert_eq!(d.name().parse::<Domain>().unwrap(), d);
    }
    assert!("tetris".parse::<Domain>().is_err());
}

#[test]
fn bundled_samples_import_and_validate() {
    for (name, text, domain, n) in [
        ("babyai.txt", BABYAI, Domain::Grippers, 6),
        ("bowls.txt", BOWLS, Domain::Rearrangement, 5),
        ("hanoi.txt", HANOI, Domain::Hanoi, 5),
    ] {
        let eps = import_file(&SourceFile::new(name, text), domain);
        let s = ImportSummary::of(&eps);
        assert_eq!(
            (s.episodes, s.valid, s.optimal_within_oracle, s.errors),
            (n, n, n, 0),
            "{name}: {s}"
        );
    }
}

#[test]
fn a_dropped_key_is_picked_up_again() {
    let eps = import_file(&SourceFile::new("babyai.txt", BABYAI), Domain::Grippers);
    let e = eps.iter().find(|e| e.id == "seed-7").unwrap();
    let plan = e.plan_text.as_ref().unwrap();
    assert_eq!(
        plan.matches("(pick-up blue-key room1)").count(),
        2,
        "{plan}"
    );
    assert!(plan.contains("(pick-up-blocker red-ball door-1-2 room1)"));
    assert_eq!((e.oracle_length, e.optimal_length), (Some(8), Some(6)));
    // The three-room chain: the key in the agent's room opens the door to the second key.
    let e = eps.iter().find(|e| e.id == "seed-1").unwrap();
    let z = e.abstraction.as_ref().unwrap().to_string();
    assert!(
        z.contains("(door-colour door-2-3 yellow)") && z.contains("(door-colour door-1-2 red)"),
        "{z}"
    );
}

#[test]
fn repeated_moves_are_kept_or_dropped_as_documented() {
    let eps = import_file(&SourceFile::new("hanoi.txt", HANOI), Domain::Hanoi);
    let e = eps.iter().find(|e| e.id == "seed-862").unwrap();
    assert_eq!(
        (e.oracle_length, e.plan_length, e.noop_steps),
        (Some(3), Some(2), 1)
    );
    assert!(e
        .plan_text
        .as_ref()
        .unwrap()
        .contains("; (no action: the brown disk already is the top of rod 3)"));
    let eps = import_file(&SourceFile::new("bowls.txt", BOWLS), Domain::Rearrangement);
    let e = eps.iter().find(|e| e.id == "seed-890").unwrap();
    assert_eq!(
        (e.oracle_length, e.plan_length, e.optimal_length),
        (Some(7), Some(7), Some(4))
    );
    assert!(e
        .plan_text
        .as_ref()
        .unwrap()
        .contains("(move blue-block-4 green-bowl-1 green green-bowl-1 green)"));
}

#[test]
fn every_bad_episode_is_reported_not_skipped() {
    let text = "[Seed] 1\n[Goal] pick up the box.\n[Initial State] Room 1 has agent, red key. Room 2 has blue box. The door connecting Room 1 and Room 2 is locked.\n[Step 1] pick up red key\n[Step 2] fly to the moon\n[Step 3] done picking up\n\n\
        [Seed] 2\n[Goal] pick up the box.\n[Initial State] Room 1 has agent, red key.\n\n\
        [Seed] 3\n[Goal] pick up the box.\n[Initial State] Room 1 has agent, red key. Room 2 has blue box. The door connecting Room 1 and Room 2 is locked.\n[Step 1] pick up red key\n[Step 3] done\n\n\
        [Seed] 4\n[Goal] pick up the box.\n[Initial State] Room 1 has agent, red key. Room 2 has blue box. The door connecting Room 1 and Room 2 is locked.\n[Step 1] pick up blue box\n[Step 2] done picking up\n\n\
        [Seed] 5\n[Goal] pick up the box.\n[Initial State] Room 1 has agent, red key. Room 2 has blue box. The door connecting Room 1 and Room 2 is locked.\n[Step 1] pick up red key\n[Step 2] toggle red door\n[Step 3] drop key in void\n[Step 4] pick up blue box\n[Step 5] done picking up\n";
    let eps = import_file(&SourceFile::new("bad.txt", text), Domain::Grippers);
    assert_eq!(eps.len(), 5);
    let err = |i: usize| eps[i].error.clone().unwrap_or_default();
    assert!(
        err(0).starts_with("bad.txt:5:10: episode seed-1: unrecognised step `fly to the moon`"),
        "{}",
        err(0)
    );
    assert!(
        err(1).contains("episode seed-2") && err(1).contains("no box"),
        "{}",
        err(1)
    );
    assert!(
        err(2).contains("bad.txt:16:1") && err(2).contains("step 3 where step 2"),
        "{}",
        err(2)
    );
    assert!(
        err(3).contains("not valid in our domain") && err(3).contains("(reachable room2)"),
        "{}",
        err(3)
    );
    assert_eq!(eps[4].error, None);
    assert_eq!(ImportSummary::of(&eps).errors, 4);
}

#[test]
fn generation_is_deterministic_and_in_range() {
    let quiet = |_| {};
    for d in Domain::ALL {
        let opts = GenerateOptions {
            domain: d,
            count: 12,
            seed: 9,
        };
        let a = generate(&opts, &quiet).unwrap();
        let b = generate(&opts, &quiet).unwrap();
        let texts = |v: &[crate::generate::Instance]| {
            v.iter()
                .map(|i| i.task.file_text() + &i.problem)
                .collect::<Vec<_>>()
        };
        assert_eq!(texts(&a), texts(&b), "{d}: same seed, different output");
        let c = generate(
            &GenerateOptions {
                seed: 10,
                ..opts.clone()
            },
            &quiet,
        )
        .unwrap();
        assert_ne!(texts(&a), texts(&c), "{d}: the seed changes nothing");
        let s = stats(d, &a);
        let (lo, hi) = d.paper().plan_length;
        assert!(
            s.plan_length.min >= lo && s.plan_length.max <= hi,
            "{d}: {s}"
        );
        for i in &a {
            // The stored problem is the stored Z, and its optimal plan is what was measured.
            let t = task_of(d, &SourceFile::new("p", i.problem.clone())).unwrap();
            let mut back = plahx_core::abstraction::Abstraction::from_task(&t);
            let mut z = i.abstraction.clone();
            for a in [&mut back, &mut z] {
                a.init.sort();
                a.goal.sort();
            }
            assert_eq!(back, z);
            assert_eq!(
                measure(&t, None).unwrap().optimal_length,
                i.measures.optimal_length
            );
        }
    }
}

#[test]
fn parsers_tolerate_unseen_colours_spacing_and_case() {
    let g = parse(
        Domain::Grippers,
        "[Goal]   Pick up the  Light-Blue box. \n[Initial State] room 1 has Agent ,  magenta key.   Room 2 has light-blue box.  The door connecting room 1 and Room 2 is locked.  ",
    )
    .unwrap();
    let z = g.abstraction().to_string();
    assert!(
        z.contains("(door-colour door-1-2 magenta)")
            && z.contains("(:goal (holding light-blue-box))"),
        "{z}"
    );

    let h = parse(
        Domain::Hanoi,
        "[Goal] Move the Light Blue disk in rod 4.\n[Initial State] Light Blue disk on top of teal disk.  teal disk in rod 2. The disks can be moved in rod 1, rod 2, rod 3 and rod 4. ",
    )
    .unwrap();
    let z = h.abstraction().to_string();
    assert!(
        z.contains("(on light-blue-disk teal-disk)") && z.contains("rod4 - rod"),
        "{z}"
    );

    let r = parse(
        Domain::Rearrangement,
        "[Goal] Put the MAGENTA blocks in navy bowls.\n[Initial State] There is an navy bowl 1,  magenta block 1 , magenta block 2 and olive block 1.",
    )
    .unwrap();
    assert_eq!(
        r.abstraction()
            .goal
            .iter()
            .map(|l| l.to_string())
            .collect::<Vec<_>>(),
        [
            "(in-colour magenta-block-1 navy)",
            "(in-colour magenta-block-2 navy)"
        ]
    );

    let b = parse(
        Domain::Blocks,
        "[Goal] stack two Rose blocks.\n[Initial State] I have 2 rose blocks (b1,b2) and other blocks. Block b1 is on the table.   Block B2 is on top of block b3. Block b3 is on the table.",
    )
    .unwrap();
    assert_eq!(b.abstraction().goal[0].to_string(), "(on b2 b1)");
}

#[test]
fn parse_errors_name_line_and_column() {
    let e = parse(Domain::Rearrangement, "[Goal] put the red blocks in blue bowls.\n[Initial State] There is a blue bowl 1, red brick 1.").unwrap_err();
    assert_eq!(e.position(), "task.txt:2:45");
    assert!(e.message.contains("unknown kind of object `brick`"), "{e}");
    let e = parse(
        Domain::Grippers,
        "[Goal] pick up the ball.\n[Initial State] Room 1 has agent, red ball, blue ball.",
    )
    .unwrap_err();
    assert!(e.message.contains("several items match `ball`"), "{e}");
    let e = parse(Domain::Blocks, "[Goal] Stack 2 rose blocks.\n[Initial State] I have 2 rose blocks (b1, b2). Block b1 is on block b2. Block b2 is on block b1.").unwrap_err();
    assert!(e.message.contains("cycle"), "{e}");
    let e = parse(Domain::Grippers, "[Goal] pick up the box.\n[Initial State] Room 1 has agent. Room 2 has red box. The door connecting Room 1 and Room 2 is open.").unwrap_err();
    assert!(e.message.contains("not supported"), "{e}");
}

#[test]
fn door_colours_that_the_keys_do_not_determine_are_an_error() {
    // Two keys in the agent's room, two doors out of it: either key could open either door.
    let text = "[Goal] pick up the box.\n[Initial State] Room 2 has agent, red key, blue key. Room 1 has green box. Room 3 has grey ball. The door connecting Room 1 and Room 2 is locked. The door connecting Room 2 and Room 3 is locked.";
    let e = parse(Domain::Grippers, text).unwrap_err();
    assert!(
        e.message.contains("do not determine the door colours"),
        "{e}"
    );
    // A stated colour settles it.
    let text = text.replace(
        "The door connecting Room 1",
        "The red door connecting Room 1",
    );
    let s = parse(Domain::Grippers, &text).unwrap();
    assert!(s
        .abstraction()
        .to_string()
        .contains("(door-colour door-2-3 blue)"));
}

#[test]
fn sampled_grippers_scenes_read_back_unambiguously() {
    use rand::SeedableRng;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut kept = 0;
    for _ in 0..300 {
        if let Some(s) = grippers::sample(&mut rng, &grippers::SampleConfig::default()) {
            let mut blind = s.clone();
            blind.doors.iter_mut().for_each(|d| d.colour = None);
            grippers::infer_door_colours(&mut blind).unwrap();
            assert_eq!(blind.doors, s.doors);
            kept += 1;
        }
    }
    assert!(kept > 150, "the sampler rejects too much: {kept} of 300");
}

#[test]
fn task_spans_split_the_two_tags() {
    let t = "[Goal] a b.\n[Initial State] c d. \n";
    let (g, i) = task_spans(t).unwrap();
    assert_eq!(
        (
            &t[g.start as usize..g.end as usize],
            &t[i.start as usize..i.end as usize]
        ),
        (" a b.", " c d.")
    );
    assert!(task_spans("no tags").is_none());
    let _ = Span::default();
}

#[test]
fn import_survives_case_spacing_line_endings_and_new_colours() {
    for (text, domain) in [
        (BABYAI, Domain::Grippers),
        (BOWLS, Domain::Rearrangement),
        (HANOI, Domain::Hanoi),
    ] {
        let shouted: String = text
            .lines()
            .map(|l| format!("{} \r\n", l.to_uppercase().replace(' ', "  ")))
            .collect();
        let recoloured = text
            .replace("red", "crimson")
            .replace("blue", "light blue")
            .replace("gray", "silver-grey")
            .replace("grey", "silver-grey");
        for variant in [shouted, recoloured] {
            let eps = import_file(&SourceFile::new("v.txt", variant.clone()), domain);
            let s = ImportSummary::of(&eps);
            assert_eq!(
                (s.valid, s.errors),
                (s.episodes, 0),
                "{domain}: {s}\n{:?}",
                eps.iter().find_map(|e| e.error.clone())
            );
        }
    }
}

#[test]
fn mutex_pruning_keeps_the_optimal_cost_of_generated_tasks() {
    use plahx_core::ground::{ground_with, GroundOptions};
    use plahx_core::heuristic::HeuristicKind;
    use plahx_core::planner::{search_and_validate, Algorithm, Status};
    use plahx_core::search::SearchOptions;
    let off = GroundOptions {
        mutex_pruning: false,
        ..GroundOptions::default()
    };
    for d in Domain::ALL {
        let opts = GenerateOptions {
            domain: d,
            count: 6,
            seed: 5,
        };
        let mut removed = 0;
        for i in generate(&opts, &|_| {}).unwrap() {
            let t = task_of(d, &SourceFile::new("p", i.problem.clone())).unwrap();
            let cost = |options: &GroundOptions| {
                let g = ground_with(&t, options);
                let started = std::time::Instant::now();
                let r = search_and_validate(
                    &t,
                    &g,
                    Algorithm::Astar,
                    HeuristicKind::Lmcut,
                    &SearchOptions::default(),
                    started,
                );
                assert_eq!(r.status, Status::Solved, "{}: {:?}", i.id, r.reason);
                (r.plan.len(), g.actions.len())
            };
            let (with, kept) = cost(&GroundOptions::default());
            let (without, all) = cost(&off);
            assert_eq!(
                with, without,
                "{}: mutex pruning changed the optimal cost",
                i.id
            );
            assert_eq!(with, i.measures.optimal_length, "{}", i.id);
            assert!(kept <= all, "{}", i.id);
            removed += all - kept;
        }
        eprintln!("{d}: mutex pruning removed {removed} ground actions over 6 tasks");
    }
}

const ANY_ITEM: &str = include_str!("../testdata/any-item/grippers.txt");

#[test]
fn a_goal_accepting_any_of_several_items_imports_and_validates() {
    let eps = import_file(&SourceFile::new("any.txt", ANY_ITEM), Domain::Grippers);
    let s = ImportSummary::of(&eps);
    assert_eq!(
        (s.episodes, s.valid, s.optimal_within_oracle, s.errors),
        (4, 4, 4, 0),
        "{s}: {:?}",
        eps.iter().map(|e| &e.error).collect::<Vec<_>>()
    );
    let by_seed = |seed: &str| {
        eps.iter()
            .find(|e| e.seed.as_deref() == Some(seed))
            .unwrap()
    };
    // The closing "done picking up" is the goal action, counted as an oracle step.
    let two = by_seed("2");
    assert_eq!((two.oracle_length, two.plan_length), (Some(5), Some(5)));
    assert!(two
        .plan_text
        .as_deref()
        .unwrap()
        .contains("; step 5: done picking up\n(done-picking-up green-ball"));
    let z = two.abstraction.as_ref().unwrap().to_string();
    assert!(
        z.contains("(wanted green-ball)") && z.contains("(wanted green-ball-2)"),
        "{z}"
    );
    assert!(
        !z.contains("(wanted red-ball)") && z.contains("(picked-wanted)"),
        "{z}"
    );
    // The oracle fetches the box behind the door; the red box beside the agent is enough.
    let three = by_seed("3");
    assert_eq!(
        (three.optimal_length, three.oracle_length),
        (Some(2), Some(5))
    );
    // A goal naming one item keeps its atom goal and its 1:0 closing step.
    let one = import_file(&SourceFile::new("b.txt", BABYAI), Domain::Grippers);
    assert!(one.iter().all(|e| !e
        .abstraction
        .as_ref()
        .unwrap()
        .to_string()
        .contains("picked-wanted")));
}

#[test]
fn any_item_goals_read_back_and_refuse_what_they_do_not_accept() {
    use rand::SeedableRng;
    let text = "[Goal] pick up a box.\n[Initial State] Room 1 has agent, red box, red box, blue ball. Room 2 has grey box. The door connecting Room 1 and Room 2 is locked.";
    let scene = parse(Domain::Grippers, text).unwrap();
    let z = scene.abstraction().to_string();
    assert_eq!(z.matches("(wanted ").count(), 3, "{z}");
    // Rendered again (any wording) and parsed back: the same Z.
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(1);
    for _ in 0..5 {
        let t = scene.render(&mut rng);
        let again = parse(Domain::Grippers, &t.file_text()).unwrap();
        assert_eq!(again.abstraction().to_string(), z, "{}", t.file_text());
    }
    // "a red box": the two red boxes only, and the colour survives rendering.
    let red = parse(Domain::Grippers, &text.replace("a box", "a red box")).unwrap();
    let zr = red.abstraction().to_string();
    assert_eq!(zr.matches("(wanted ").count(), 2, "{zr}");
    assert!(red.render(&mut rng).goal.contains("a red box"));
    // One match: the plain atom goal, whatever the article.
    let ball = parse(Domain::Grippers, &text.replace("a box", "a ball")).unwrap();
    assert!(ball
        .abstraction()
        .to_string()
        .contains("(holding blue-ball)"));
    // "the box" with several boxes is still ambiguous, and the message says how to fix it.
    let e = parse(Domain::Grippers, &text.replace("a box", "the box")).unwrap_err();
    assert!(e.message.contains("say `a box`"), "{e}");
    // Done while holding an item the goal does not accept.
    let bad = "[Seed] 9\n[Goal] pick up a box.\n[Initial State] Room 1 has agent, grey key, red box. Room 2 has blue box. The door connecting Room 1 and Room 2 is locked.\n[Step 1] pick up grey key\n[Step 2] done picking up\n";
    let eps = import_file(&SourceFile::new("bad.txt", bad), Domain::Grippers);
    let err = eps[0].error.as_deref().unwrap();
    assert!(
        err.contains("which the goal does not ask for") && err.contains("bad.txt:5"),
        "{err}"
    );
}
