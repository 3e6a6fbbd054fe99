//! The translation loop end to end on the oracle backend (the ground truth), and model output
//! as untrusted input: the oracle returns whatever it is told is the truth verbatim, so
//! garbage, truncation, wrong names and huge output all go through the real checker.

use plahx_domains::generate::candidate;
use plahx_domains::Domain;
use plahx_translate::solve::{solve_text, LocalPlanner};
use plahx_translate::{
    BackendKind, OutcomeClass, TargetDomain, TranslateConfig, TranslateError, TranslateRequest,
    Translator,
};

fn oracle(repair: usize) -> Translator {
    Translator::new(TranslateConfig {
        llm: BackendKind::Oracle,
        cache: false,
        repair,
        ..TranslateConfig::default()
    })
    .unwrap()
}

/// A generated task of `domain` outside the train split (the evaluated benchmark's seed 0).
fn task(domain: Domain, k: u64) -> (String, String) {
    (k..k + 500)
        .find_map(|i| candidate(domain, 0, i).unwrap())
        .map(|inst| (inst.task.file_text(), inst.abstraction.to_string()))
        .unwrap()
}

#[test]
fn the_oracle_reads_every_domain_and_plahx_solves_it() {
    let t = oracle(0);
    for d in Domain::ALL {
        let (text, z) = task(d, 3);
        let target = TargetDomain::builtin(d);
        let tr = t.translate(&target, &text).unwrap();
        assert!(tr.failure.is_none(), "{d}: {:?}", tr.failure);
        assert_eq!(tr.z.as_ref().unwrap().to_string(), z, "{d}");
        let r = solve_text(&t, &target, &text, &LocalPlanner::default()).unwrap();
        assert_eq!(r.status, OutcomeClass::Success, "{d}: {:?}", r.error);
        assert!(!r.plan.is_empty());
        assert_eq!(r.planner.as_ref().unwrap().plan, r.plan);
    }
}

fn with_truth(t: &Translator, truth: &str) -> plahx_translate::Translation {
    let d = TargetDomain::builtin(Domain::Blocks);
    t.translate_with(TranslateRequest {
        domain: &d,
        text: "[Goal] Stack 2 red blocks.\n[Initial State] I have 2 red blocks (b1, b2).",
        demos: Some(&[]),
        truth: Some(truth),
        grammar: None,
        fewer_facts: None,
        verifier: None,
    })
    .unwrap()
}

#[test]
fn untrusted_output_ends_in_located_classified_errors() {
    let t = oracle(0);
    let cases: Vec<(String, &str)> = vec![
        ("".into(), "empty"),
        (
            "I am sorry, I cannot help with that.".into(),
            "completion:1:",
        ),
        (
            "(:objects b1 b2 - block)\n(:init (ontable b1) (ontable b2".into(),
            "completion:2:",
        ),
        (
            "(:objects b1 - block)\n(:init (onn b1))\n(:goal (holding b1))".into(),
            "completion:2:",
        ),
        (
            "(:objects b1 - block)\n(:init (on b1))\n(:goal (holding b1))".into(),
            "completion:2:",
        ),
        (
            "(:objects b1 - block)\n(:init (clear b9))\n(:goal (holding b1))".into(),
            "completion:2:",
        ),
        (
            "(:objects b1 - brick)\n(:init)\n(:goal (holding b1))".into(),
            "completion:1:",
        ),
        (
            format!(
                "(:objects b1 - block)\n(:init{})",
                " (clear b1)".repeat(50_000)
            ),
            "completion:2:",
        ),
        ("))))((((".into(), "completion:1:"),
    ];
    for (out, pos) in cases {
        let tr = with_truth(&t, &out);
        let f = tr.failure.as_ref().expect("a failure");
        assert_eq!(f.class, OutcomeClass::SyntaxError, "{out:.80}");
        if pos == "empty" {
            assert!(f.message.contains("empty"), "{f}");
        } else {
            assert!(
                f.position.as_deref().unwrap_or("").starts_with(pos),
                "{out:.80}: {f}"
            );
        }
        assert!(tr.z.is_none());
    }
    // Prose around a valid Z is fine.
    let ok = with_truth(
        &t,
        "Sure!\n```\n(:objects b1 - block)\n(:init (ontable b1) (clear b1) (handempty))\n(:goal (holding b1))\n```",
    );
    assert!(ok.failure.is_none(), "{:?}", ok.failure);
}

#[test]
fn empty_and_absurd_task_texts_are_refused() {
    let t = oracle(0);
    let d = TargetDomain::builtin(Domain::Blocks);
    for text in ["", "   \n", "42 !!", "a\u{0}b stack blocks"] {
        match t.translate(&d, text) {
            Err(TranslateError::BadTask(m)) => assert!(!m.is_empty()),
            other => panic!("{text:?}: {other:?}"),
        }
    }
    let long = "stack ".repeat(5000);
    assert!(matches!(
        t.translate(&d, &long),
        Err(TranslateError::BadTask(_))
    ));
}

#[test]
fn the_oracle_refuses_text_outside_the_benchmark_phrasing() {
    let t = oracle(0);
    let d = TargetDomain::builtin(Domain::Hanoi);
    let e = t
        .translate(&d, "Please tidy up the disks somehow.")
        .unwrap_err();
    assert!(e.to_string().contains("benchmark"), "{e}");
}

#[test]
fn the_repair_loop_runs_only_on_failures_and_keeps_every_round() {
    // The oracle repeats its (wrong) truth, so every round fails the same way: R + 1 rounds.
    let t = oracle(2);
    let tr = with_truth(
        &t,
        "(:objects b1 - block)\n(:init (clear b2))\n(:goal (holding b1))",
    );
    assert_eq!(tr.attempts.len(), 3);
    assert!(tr.attempts.iter().all(|a| a.failure.is_some()));
    let ok = with_truth(
        &t,
        "(:objects b1 - block)\n(:init (ontable b1) (clear b1) (handempty))\n(:goal (holding b1))",
    );
    assert_eq!(ok.attempts.len(), 1);
}

#[test]
fn a_planner_failure_is_plan_invalid() {
    let t = oracle(0);
    let d = TargetDomain::builtin(Domain::Blocks);
    // Checks, but unsolvable: the hand holds nothing and b1 is nowhere.
    let truth = "(:objects b1 - block)\n(:init)\n(:goal (holding b1))";
    let tr = t
        .translate_with(TranslateRequest {
            domain: &d,
            text: "[Goal] Hold b1.\n[Initial State] I have 1 red block (b1).",
            demos: Some(&[]),
            truth: Some(truth),
            grammar: None,
            fewer_facts: None,
            verifier: Some(&mut |task| {
                let r = plahx_translate::solve::PlanStage::plan(&LocalPlanner::default(), task)?;
                if r.status == plahx_core::planner::Status::Solved {
                    Ok(())
                } else {
                    Err(plahx_translate::solve::plan_failure(&r))
                }
            }),
        })
        .unwrap();
    let f = tr.failure.unwrap();
    assert_eq!(f.class, OutcomeClass::PlanInvalid);
    assert!(f.message.contains("unsolvable"), "{f}");
}
