//! deploy/: every Kubernetes manifest parses and has what a cluster needs, and every
//! `plahx …` command line in the manifests, sbatch scripts and systemd units is accepted by
//! the binary's argument parser. Shell lines are expanded by bash itself (with every variable
//! set to a placeholder), so quoting and word splitting are the real ones; `--help` at the end
//! makes the parser check every flag and value without running anything.

use super::common::{plahx, repo};
use serde_yaml::Value;
use std::path::{Path, PathBuf};

fn files(dir: &Path) -> Vec<PathBuf> {
    let mut out: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.is_file())
        .collect();
    out.sort();
    out
}

fn manifests() -> Vec<(PathBuf, Value)> {
    let mut docs = Vec::new();
    for f in files(&repo().join("deploy/k8s")) {
        let text = std::fs::read_to_string(&f).unwrap();
        for d in serde_yaml::Deserializer::from_str(&text) {
            let v = Value::deserialize(d).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
            if !v.is_null() {
                docs.push((f.clone(), v));
            }
        }
    }
    docs
}

use serde::Deserialize;

/// Checks one command line (words after `plahx`) with the real parser.
fn accepted(words: &[String], origin: &str) {
    assert!(!words.is_empty(), "{origin}: an empty plahx command");
    let out = plahx().args(words).arg("--help").output().unwrap();
    assert!(
        out.status.success(),
        "{origin}: `plahx {}` is rejected:\n{}",
        words.join(" "),
        String::from_utf8_lossy(&out.stderr)
    );
    if words.iter().any(|w| w.starts_with("0.0.0.0")) {
        assert!(
            words.iter().any(|w| w == "--token-file"),
            "{origin}: listening on all addresses needs --token-file: {words:?}"
        );
    }
}

fn containers(doc: &Value) -> Vec<&Value> {
    doc["spec"]["template"]["spec"]["containers"]
        .as_sequence()
        .map(|s| s.iter().collect())
        .unwrap_or_default()
}

#[test]
fn the_kubernetes_manifests_parse_and_hang_together() {
    let docs = manifests();
    let kind = |k: &str, name: &str| {
        docs.iter()
            .find(|(_, d)| d["kind"] == k && d["metadata"]["name"] == name)
            .map(|(_, d)| d)
            .unwrap_or_else(|| panic!("no {k} {name} in deploy/k8s"))
    };
    let coordinator = kind("Deployment", "plahx-coordinator");
    let service = kind("Service", "plahx-coordinator");
    let workers = kind("Deployment", "plahx-worker");
    kind("Job", "plahx-sweep");
    kind("Secret", "plahx-token");
    // The Service selects the coordinator's pods.
    let labels = &coordinator["spec"]["template"]["metadata"]["labels"];
    for (k, v) in service["spec"]["selector"].as_mapping().unwrap() {
        assert_eq!(
            &labels[k], v,
            "the Service's selector {k:?} misses the coordinator"
        );
    }
    // Workers: /dev/shm is a memory-medium emptyDir.
    let volumes = workers["spec"]["template"]["spec"]["volumes"]
        .as_sequence()
        .unwrap();
    let mounts = containers(workers)[0]["volumeMounts"]
        .as_sequence()
        .unwrap();
    let shm = mounts
        .iter()
        .find(|m| m["mountPath"] == "/dev/shm")
        .expect("a /dev/shm mount");
    let vol = volumes.iter().find(|v| v["name"] == shm["name"]).unwrap();
    assert_eq!(vol["emptyDir"]["medium"], "Memory");
    // Every container's command line parses; every secret it names exists.
    let mut commands = 0;
    for (f, d) in &docs {
        for c in containers(d) {
            let cmd: Vec<String> = c["command"]
                .as_sequence()
                .into_iter()
                .flatten()
                .chain(c["args"].as_sequence().into_iter().flatten())
                .map(|w| w.as_str().unwrap().to_string())
                .collect();
            if cmd.first().map(String::as_str) == Some("plahx") {
                accepted(&cmd[1..], &f.display().to_string());
                commands += 1;
            }
        }
        for v in d["spec"]["template"]["spec"]["volumes"]
            .as_sequence()
            .into_iter()
            .flatten()
        {
            if let Some(s) = v["secret"]["secretName"].as_str() {
                kind("Secret", s);
            }
        }
    }
    assert_eq!(commands, 3, "coordinator, workers and the sweep");
}

/// `plahx …` lines of a shell or systemd file, continuation lines joined.
fn plahx_lines(text: &str) -> Vec<String> {
    let joined = text.replace("\\\n", " ");
    joined
        .lines()
        .map(str::trim)
        .filter(|l| !l.starts_with('#'))
        .filter_map(|l| {
            let l = l.strip_prefix("ExecStart=").unwrap_or(l);
            let at = l
                .split_whitespace()
                .position(|w| w == "plahx" || w.ends_with("/plahx"))?;
            let words: Vec<&str> = l.split_whitespace().skip(at + 1).collect();
            let sub = words.first()?;
            [
                "coordinator",
                "worker",
                "sweep",
                "report",
                "plan",
                "status",
                "watch",
            ]
            .contains(sub)
            .then(|| words.join(" "))
        })
        .map(|l| {
            l.trim_end_matches('&')
                .trim_end_matches("|| status=$?")
                .trim_end_matches("|| true")
                .trim()
                .to_string()
        })
        .collect()
}

/// The words bash makes of a line: variables the file sets with systemd's `Environment=` take
/// that value, every other `$VAR`, `${VAR…}` and systemd `%x` is "1".
fn words(line: &str, file: &str) -> Vec<String> {
    let line = line.replace("%H", "1").replace("%i", "1");
    let script = format!("set -u; printf '%s\\n' {line}");
    let mut cmd = std::process::Command::new("bash");
    cmd.args(["-c", &script])
        .env_clear()
        .env("PATH", "/usr/bin:/bin");
    let mut rest = line.as_str();
    while let Some(at) = rest.find('$') {
        let name: String = rest[at + 1..]
            .trim_start_matches('{')
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if !name.is_empty() {
            let set = file.lines().find_map(|l| {
                l.strip_prefix("Environment=")?
                    .strip_prefix(&format!("{name}="))
            });
            cmd.env(&name, set.unwrap_or("1"));
        }
        rest = &rest[at + 1..];
    }
    let out = cmd.output().unwrap();
    assert!(
        out.status.success(),
        "bash cannot expand `{line}`: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout)
        .lines()
        .map(str::to_string)
        .collect()
}

#[test]
fn every_command_line_in_the_scripts_and_units_parses() {
    let mut seen = Vec::new();
    for dir in ["deploy/slurm", "deploy/systemd"] {
        // The launch files themselves (not helpers such as local-slurm-test.sh).
        for f in files(&repo().join(dir)).into_iter().filter(|f| {
            f.extension()
                .is_some_and(|e| e == "sbatch" || e == "service")
        }) {
            let text = std::fs::read_to_string(&f).unwrap();
            let lines = plahx_lines(&text);
            assert!(!lines.is_empty(), "{} runs no plahx command", f.display());
            for l in lines {
                let w = words(&l, &text);
                accepted(&w, &f.display().to_string());
                seen.push(w[0].clone());
            }
        }
    }
    for sub in ["coordinator", "worker", "sweep", "report"] {
        assert!(
            seen.iter().any(|s| s == sub),
            "no `plahx {sub}` in deploy/: {seen:?}"
        );
    }
}

#[test]
fn the_sbatch_scripts_are_valid_bash() {
    for f in files(&repo().join("deploy/slurm")) {
        let out = std::process::Command::new("bash")
            .arg("-n")
            .arg(&f)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}: {}",
            f.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
}

/// The sbatch script on a real single-node Slurm (opt-in: it starts munged, slurmctld and
/// slurmd as root; needs Debian's slurm-wlm and munge).
#[test]
fn the_sbatch_script_runs_a_sweep_on_a_local_slurm() {
    if std::env::var_os("PLAHX_TEST_SLURM").is_none() {
        return super::common::skip(
            "set PLAHX_TEST_SLURM=1 to run the sweep on a local Slurm (root, slurm-wlm, munge)",
        );
    }
    let out = std::process::Command::new(repo().join("deploy/slurm/local-slurm-test.sh"))
        .arg(env!("CARGO_BIN_EXE_plahx"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    if out.status.code() == Some(3) {
        return super::common::skip(text.trim());
    }
    assert!(
        out.status.success(),
        "{text}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}
