//! The openai backend against a real OpenAI-compatible server: PyPI's `xllamacpp` (llama.cpp's
//! server) serving the SmolLM2 GGUF on 127.0.0.1 at a free port. Skips with a printed reason
//! when `xllamacpp` or the model is missing (`.ci/run` installs both).

use plahx_domains::Domain;
use plahx_translate::demos::train_split;
use plahx_translate::{
    models, BackendKind, TargetDomain, TranslateConfig, TranslateError, TranslateRequest,
    Translator,
};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const SERVER: &str = r#"
import sys, time, xllamacpp as x
p = x.CommonParams()
p.model.path = sys.argv[1]
p.port = int(sys.argv[2])
p.n_ctx = 2048
p.cpuparams.n_threads = 2
p.cpuparams_batch.n_threads = 2
s = x.Server(p)
print("ready", flush=True)
while True:
    time.sleep(60)
"#;

struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn start() -> Option<(Server, String)> {
    let model = models::default_model_path();
    if !model.is_file() {
        eprintln!(
            "skipped: no model at {} (run `plahx model fetch`)",
            model.display()
        );
        return None;
    }
    let ok = Command::new("python3")
        .args(["-c", "import xllamacpp"])
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !ok {
        eprintln!("skipped: python3 cannot import xllamacpp (python3 -m pip install xllamacpp)");
        return None;
    }
    let port = free_port();
    // The server's log goes to a file, shown if it dies before it is healthy.
    let log = tempfile::NamedTempFile::new().unwrap();
    let child = Command::new("python3")
        .args(["-c", SERVER])
        .arg(&model)
        .arg(port.to_string())
        .stdout(Stdio::null())
        .stderr(log.reopen().unwrap())
        .spawn()
        .unwrap();
    let mut server = Server(child);
    let url = format!("http://127.0.0.1:{port}");
    let deadline = Instant::now() + Duration::from_secs(180);
    let agent = ureq::Agent::new_with_defaults();
    while Instant::now() < deadline {
        if let Some(status) = server.0.try_wait().unwrap() {
            let text = std::fs::read_to_string(log.path()).unwrap_or_default();
            let tail: Vec<&str> = text.lines().rev().take(20).collect();
            panic!(
                "xllamacpp exited ({status}) before it was healthy:\n{}",
                tail.into_iter().rev().collect::<Vec<_>>().join("\n")
            );
        }
        if let Ok(r) = agent.get(format!("{url}/health")).call() {
            if r.status() == 200 {
                return Some((server, format!("{url}/v1")));
            }
        }
        std::thread::sleep(Duration::from_millis(250));
    }
    panic!("xllamacpp did not become healthy within 180 s");
}

#[test]
fn a_real_server_answers_under_the_grammar_with_usage_and_its_own_tokenizer() {
    let Some((_server, url)) = start() else {
        return;
    };
    let t = Translator::new(TranslateConfig {
        llm: BackendKind::Openai,
        llm_url: Some(url.clone()),
        cache: false,
        shots: 1,
        max_tokens: 48,
        // Out of reach: what is asserted is the answer, not the time, and a loaded 2-core
        // machine serves slowly.
        llm_timeout: 3600.0,
        ..TranslateConfig::default()
    })
    .unwrap();
    let d = TargetDomain::builtin(Domain::Blocks);
    let shots = train_split(&d, 1, &Default::default()).unwrap();
    let text = "[Goal] Stack 2 red blocks.\n[Initial State] I have 2 red blocks (b1, b2). Block b1 is on the table. Block b2 is on the table.";
    let p = plahx_translate::prompt::abstraction_prompt(&d, &shots, text);
    let counted = t.count_tokens(&p).unwrap().expect("llama-server tokenizes");
    let tr = t
        .translate_with(TranslateRequest {
            domain: &d,
            text,
            demos: Some(&shots),
            truth: None,
            grammar: Some(true),
            fewer_facts: None,
            verifier: None,
        })
        .unwrap();
    let a = &tr.attempts[0];
    assert!(a.completion.starts_with("(:objects "), "{:?}", a.completion);
    assert!(a.completion_tokens > 0 && a.completion_tokens <= 48);
    // The server's usage and its tokenizer agree on the prompt.
    assert!(
        a.prompt_tokens.abs_diff(counted) <= 2,
        "{} vs {counted}",
        a.prompt_tokens
    );

    // A wrong route is an HTTP error naming the status, not a panic or a hang.
    let bad = Translator::new(TranslateConfig {
        llm: BackendKind::Openai,
        llm_url: Some(format!("{url}/nowhere")),
        cache: false,
        shots: 0,
        retries: 1,
        llm_timeout: 20.0,
        ..TranslateConfig::default()
    })
    .unwrap();
    match bad.translate(&d, text) {
        Err(TranslateError::Backend { message, .. }) => {
            assert!(message.contains("HTTP"), "{message}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn an_unreachable_server_is_a_backend_error() {
    let port = free_port();
    let t = Translator::new(TranslateConfig {
        llm: BackendKind::Openai,
        llm_url: Some(format!("http://127.0.0.1:{port}/v1")),
        cache: false,
        shots: 0,
        llm_timeout: 5.0,
        ..TranslateConfig::default()
    })
    .unwrap();
    let e = t
        .translate(
            &TargetDomain::builtin(Domain::Blocks),
            "Stack the red blocks on b1.",
        )
        .unwrap_err();
    assert!(matches!(e, TranslateError::Backend { .. }), "{e}");
}
