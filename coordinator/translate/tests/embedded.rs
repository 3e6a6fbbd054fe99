#![cfg(feature = "embedded")]
//! The embedded backend on the real SmolLM2-135M GGUF (fetched by `.ci/run` with
//! `plahx model fetch`). Few, short prompts: one shot, small token caps. Skips with a printed
//! reason when the model file is absent.

use plahx_domains::Domain;
use plahx_translate::backend::llama::{Batch, Context, Model, Sampler};
use plahx_translate::backend::FinishReason;
use plahx_translate::demos::train_split;
use plahx_translate::{
    models, BackendKind, OutcomeClass, TargetDomain, TranslateConfig, TranslateRequest, Translator,
};
use std::sync::{Mutex, MutexGuard, OnceLock};

/// llama.cpp's worker threads spin while they wait for each other, so two contexts decoding
/// at once on a 2-core machine slow each other twenty-fold (measured: 6 s alone, over 120 s
/// side by side). The tests here therefore take turns, as translations in one process do.
fn model_turn() -> MutexGuard<'static, ()> {
    static TURN: Mutex<()> = Mutex::new(());
    TURN.lock().unwrap_or_else(|e| e.into_inner())
}

/// The wall-clock cap of these tests: what they assert is the text, never the time, so the
/// cap only guards against a hang.
const NO_CLOCK: f64 = 3600.0;

fn model() -> Option<std::path::PathBuf> {
    let p = std::env::var_os("PLAHX_TEST_MODEL")
        .map(Into::into)
        .unwrap_or_else(models::default_model_path);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!(
            "skipped: no model at {} (run `plahx model fetch`)",
            p.display()
        );
        None
    }
}

/// One translator for the whole file: loading the model is the slow part.
fn translator() -> Option<&'static Translator> {
    static T: OnceLock<Option<Translator>> = OnceLock::new();
    T.get_or_init(|| {
        let path = model()?;
        Some(
            Translator::new(TranslateConfig {
                llm: BackendKind::Embedded,
                model_path: Some(path),
                cache: false,
                shots: 1,
                max_tokens: 48,
                context: 2048,
                llm_timeout: NO_CLOCK,
                ..TranslateConfig::default()
            })
            .unwrap(),
        )
    })
    .as_ref()
}

const TASK: &str = "[Goal] Stack 2 red blocks.\n[Initial State] I have 2 red blocks (b1, b2). Block b1 is on the table. Block b2 is on the table.";

fn run(t: &Translator, grammar: bool) -> plahx_translate::Translation {
    let d = TargetDomain::builtin(Domain::Blocks);
    let shots = train_split(&d, 1, &Default::default()).unwrap();
    t.translate_with(TranslateRequest {
        domain: &d,
        text: TASK,
        demos: Some(&shots),
        truth: None,
        grammar: Some(grammar),
        fewer_facts: None,
        verifier: None,
    })
    .unwrap()
}

#[test]
fn grammar_decoding_writes_the_z_layout_and_the_prefix_is_reused() {
    let _turn = model_turn();
    let Some(t) = translator() else { return };
    let a = run(t, true);
    let first = &a.attempts[0];
    assert!(first.prompt_tokens > 50, "{first:?}");
    assert!(first.completion_tokens > 0 && first.completion_tokens <= 48);
    // The grammar forces the layout from the first character.
    assert!(
        first.completion.starts_with("(:objects "),
        "{:?}",
        first.completion
    );
    if let Some(f) = &a.failure {
        // Only what a context-free grammar cannot rule out, or the token cap.
        assert_eq!(f.class, OutcomeClass::SyntaxError);
        assert!(
            f.message.contains("token cap")
                || f.message.contains("object")
                || f.message.contains("type"),
            "{f}"
        );
    }
    // Same demonstrations, same query: everything but the last token comes from the KV cache.
    let b = run(t, true);
    assert!(b.attempts[0].reused_prompt_tokens >= first.prompt_tokens - 1);
    // Greedy decoding is deterministic.
    assert_eq!(a.attempts[0].completion, b.attempts[0].completion);
}

/// Greedy decoding asks the grammar about its pick only, and filters the whole vocabulary
/// only when the pick is refused; a draw at a temperature always filters first. At a
/// temperature this low the draw is the best allowed token, so both must write the same text,
/// here under a grammar the model's own first choice breaks.
#[test]
fn greedy_grammar_decoding_picks_what_filtering_first_picks() {
    let _turn = model_turn();
    let Some(path) = model() else { return };
    let model = Model::load(&path).unwrap();
    let grammar = r#"root ::= "(" [a-z]+ " " [0-9]+ ")" (" (" [a-z]+ ")")*"#;
    let free = decode(&model, None, 0.0);
    let greedy = decode(&model, Some(grammar), 0.0);
    let cold = decode(&model, Some(grammar), 1e-4);
    assert!(!free.starts_with('('), "{free:?}");
    assert!(greedy.starts_with('(') && greedy.len() > 10, "{greedy:?}");
    assert_eq!(greedy, cold);
}

/// Up to 24 tokens after a plain prompt.
fn decode(model: &Model, grammar: Option<&str>, temperature: f32) -> String {
    let mut ctx = Context::new(model, 512, 512, 2).unwrap();
    let prompt = model
        .tokenize("Write a short story about a cat named Tom.")
        .unwrap();
    let mut batch = Batch::new(prompt.len());
    for (i, &t) in prompt.iter().enumerate() {
        batch.push(t, i, i + 1 == prompt.len()).unwrap();
    }
    ctx.decode(&batch).unwrap();
    let mut sampler = Sampler::new(model, grammar, temperature, 7).unwrap();
    let mut text = Vec::new();
    for pos in prompt.len()..prompt.len() + 24 {
        let t = sampler.sample(&ctx).unwrap();
        if model.is_end_of_generation(t) {
            break;
        }
        text.extend(model.piece(t));
        batch.clear();
        batch.push(t, pos, true).unwrap();
        ctx.decode(&batch).unwrap();
    }
    String::from_utf8_lossy(&text).into_owned()
}

#[test]
fn the_context_budget_is_measured_with_the_models_tokenizer() {
    let _turn = model_turn();
    let Some(path) = model() else { return };
    // ℓ_max below the 6-shot prompt's length: overflow, classified, no generation.
    let t = Translator::new(TranslateConfig {
        llm: BackendKind::Embedded,
        model_path: Some(path),
        cache: false,
        context: 300,
        max_tokens: 16,
        llm_timeout: NO_CLOCK,
        ..TranslateConfig::default()
    })
    .unwrap();
    let tr = t
        .translate(&TargetDomain::builtin(Domain::Blocks), TASK)
        .unwrap();
    let f = tr.failure.unwrap();
    assert_eq!(f.class, OutcomeClass::ContextOverflow);
    assert!(tr.attempts[0].prompt_tokens >= 300);
    assert_eq!(tr.attempts[0].finish, None);
}

#[test]
fn a_tiny_token_cap_truncates_into_a_syntax_error() {
    let _turn = model_turn();
    let Some(path) = model() else { return };
    let t = Translator::new(TranslateConfig {
        llm: BackendKind::Embedded,
        model_path: Some(path),
        cache: false,
        shots: 1,
        max_tokens: 4,
        context: 2048,
        llm_timeout: NO_CLOCK,
        ..TranslateConfig::default()
    })
    .unwrap();
    let tr = t
        .translate(&TargetDomain::builtin(Domain::Blocks), TASK)
        .unwrap();
    let a = &tr.attempts[0];
    assert_eq!(a.finish, Some(FinishReason::Length));
    assert_eq!(a.completion_tokens, 4);
    let f = tr.failure.unwrap();
    assert_eq!(f.class, OutcomeClass::SyntaxError);
    assert!(f.message.contains("token cap"), "{f}");
}
