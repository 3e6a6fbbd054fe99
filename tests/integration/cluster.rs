//! The cluster as a user starts it: a real coordinator and real worker processes on
//! loopback, `plahx plan --cluster` against them, and the faults the cluster promises to
//! survive. Every test uses its own free port, state directory and shared-memory prefix, and
//! kills what it started when it ends.

use crate::common::{self, code, json, plan_args, stderr, write};
use serde_json::Value;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// A marker every process a test starts inherits, so the test can find them in /proc.
const MARK: &str = "PLAHX_TEST_MARK";

/// A coordinator and its workers, killed on drop.
pub(crate) struct TestCluster {
    pub(crate) url: String,
    /// This cluster's iceoryx2 prefix (unique per test).
    prefix: String,
    coordinator: Child,
    workers: Vec<Child>,
    pub(crate) dir: tempfile::TempDir,
    token: Option<PathBuf>,
}

impl TestCluster {
    fn start(workers: usize, transport: &str, token: Option<&str>) -> TestCluster {
        Self::start_with(workers, transport, token, &[])
    }

    /// `extra`: more coordinator flags.
    pub(crate) fn start_with(
        workers: usize,
        transport: &str,
        token: Option<&str>,
        extra: &[&str],
    ) -> TestCluster {
        let dir = tempfile::tempdir().unwrap();
        let token = token.map(|t| write(dir.path(), "token", t));
        let prefix = plahx_proto::shm::ShmConfig::unique("t")
            .prefix()
            .to_string();
        let mut c = TestCluster {
            url: String::new(),
            coordinator: Self::spawn_coordinator(dir.path(), token.as_deref(), &prefix, extra),
            prefix,
            workers: Vec::new(),
            dir,
            token,
        };
        c.url = format!("http://{}", c.wait_ready());
        for i in 0..workers {
            c.add_worker(
                &format!("w{}", i + 1),
                transport,
                c.token.clone().as_deref(),
            );
        }
        c.wait_workers(workers);
        c
    }

    fn spawn_coordinator(dir: &Path, token: Option<&Path>, prefix: &str, extra: &[&str]) -> Child {
        let mut cmd = common::plahx();
        cmd.env(MARK, dir.as_os_str())
            .args([
                "coordinator",
                "--listen",
                "127.0.0.1:0",
                "--lease-ms",
                "1500",
            ])
            .arg("--ready-file")
            .arg(dir.join("ready"))
            .arg("--state-dir")
            .arg(dir.join("state"))
            .arg("--shm-prefix")
            .arg(prefix)
            .args(extra)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null());
        if let Some(t) = token {
            cmd.arg("--token-file").arg(t);
        }
        cmd.spawn().expect("the coordinator starts")
    }

    fn wait_ready(&mut self) -> String {
        let file = self.dir.path().join("ready");
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            if let Ok(t) = std::fs::read_to_string(&file) {
                if t.ends_with('\n') {
                    return t.trim().to_string();
                }
            }
            assert!(
                self.coordinator.try_wait().unwrap().is_none(),
                "the coordinator exited"
            );
            assert!(
                Instant::now() < deadline,
                "the coordinator never became ready"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    fn add_worker(&mut self, name: &str, transport: &str, token: Option<&Path>) {
        let mut cmd = common::plahx();
        cmd.env(MARK, self.dir.path().as_os_str())
            .args([
                "worker",
                "--coordinator",
                &self.url,
                "--name",
                name,
                "--threads",
                "1",
            ])
            .args(["--transport", transport])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped());
        if let Some(t) = token {
            cmd.arg("--token-file").arg(t);
        }
        self.workers.push(cmd.spawn().expect("a worker starts"));
    }

    /// Waits until `n` workers are attached (`plahx status`).
    fn wait_workers(&self, n: usize) {
        let deadline = Instant::now() + Duration::from_secs(30);
        loop {
            let out = self.plahx(&["status", &self.url, "--json"]);
            if code(&out) == 0 && json(&out)["workers"].as_array().map_or(0, |w| w.len()) >= n {
                return;
            }
            assert!(
                Instant::now() < deadline,
                "{n} workers never joined: {}",
                stderr(&out)
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// `plahx` marked as this cluster's (no token added).
    fn command(&self) -> Command {
        let mut cmd = common::plahx();
        cmd.env(MARK, self.dir.path().as_os_str());
        cmd
    }

    /// Runs `plahx args…`, with the cluster's token when it has one.
    pub(crate) fn plahx(&self, args: &[&str]) -> std::process::Output {
        let mut cmd = self.command();
        cmd.args(args);
        if let Some(t) = &self.token {
            cmd.arg("--token-file").arg(t);
        }
        cmd.output().expect("plahx runs")
    }
}

impl Drop for TestCluster {
    fn drop(&mut self) {
        for w in &mut self.workers {
            let _ = w.kill();
            let _ = w.wait();
        }
        let _ = self.coordinator.kill();
        let _ = self.coordinator.wait();
        // Killed processes leave their segments; the prefix is this test's alone.
        if let Ok(config) = plahx_proto::shm::ShmConfig::new(&self.prefix) {
            let _ = plahx_proto::shm::remove_prefix(&config);
        }
    }
}

/// How many jobs the journal of the cluster in `dir` took in, and the journal's text.
pub(crate) fn submitted_jobs(dir: &Path) -> (usize, String) {
    let journal = std::fs::read_to_string(dir.join("state/jobs.jsonl")).unwrap();
    let n = journal
        .lines()
        .filter(|l| l.contains("\"submitted\""))
        .count();
    (n, journal)
}

/// A task for cluster runs: IPC blocks 7-0 when ../shared is there, else a gripper task
/// written for the tests (either way one the population works on for many generations).
fn task(dir: &Path) -> (PathBuf, PathBuf) {
    if let Some(shared) = common::shared_dir() {
        let d = shared.join("benchmarks/ipc/downward-benchmarks/blocks");
        if d.join("probBLOCKS-7-0.pddl").is_file() {
            return (d.join("domain.pddl"), d.join("probBLOCKS-7-0.pddl"));
        }
    }
    common::skip("../shared absent: using the tests' own gripper task instead of IPC blocks 7-0");
    (
        write(dir, "gripper.pddl", common::GRIPPER_DOMAIN),
        write(dir, "gripper-6.pddl", &common::gripper_problem(6)),
    )
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The parts of a `--json` report that must not depend on where islands ran.
fn outcome(v: &Value) -> Value {
    let mut p = v["plahx"].clone();
    for k in ["cpu_seconds", "seconds"] {
        p[k] = Value::Null;
    }
    for a in p["archive"].as_array_mut().unwrap() {
        a["seconds"] = Value::Null;
    }
    for b in p["f_global"].as_array_mut().unwrap() {
        b["seconds"] = Value::Null;
    }
    serde_json::json!({ "plan": v["plan"], "status": v["status"], "plahx": p })
}

const CONFIG: &str = "population = 16\nislands = 4\nmigrate_every = 2\nseed = 3\n";

fn in_process(config: &Path, d: &Path, p: &Path) -> Value {
    let out = common::run(&plan_args(d, p, &["--config", s(config), "--json"]));
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    json(&out)
}

/// `plahx plan --json` of `d`/`p` with `config` on the cluster `c`, which must succeed.
fn plan_on(c: &TestCluster, d: &Path, p: &Path, config: &Path) -> Value {
    let out = c.plahx(&plan_args(
        d,
        p,
        &["--config", s(config), "--json", "--cluster", &c.url],
    ));
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    json(&out)
}

fn check_valid(d: &Path, p: &Path, report: &Value, dir: &Path) {
    let plan: Vec<&str> = report["plan"]
        .as_array()
        .unwrap()
        .iter()
        .map(|a| a.as_str().unwrap())
        .collect();
    let file = write(dir, "plan.txt", &plan.join("\n"));
    let out = common::run(&["validate", "-d", s(d), "-p", s(p), "--plan", s(&file)]);
    assert_eq!(
        code(&out),
        0,
        "plahx validate rejects the cluster's plan: {}",
        stderr(&out)
    );
}

fn two_workers_give_the_in_process_run(transport: &str) {
    let c = TestCluster::start(2, transport, None);
    let (d, p) = task(c.dir.path());
    let config = write(c.dir.path(), "plahx.toml", CONFIG);
    let cluster = plan_on(&c, &d, &p, &config);
    assert_eq!(cluster["cluster"]["workers"], 2, "both workers ran islands");
    for w in ["w1", "w2"] {
        assert_eq!(cluster["cluster"]["transport"][w], transport);
    }
    assert!(cluster["cluster"]["bytes_sent"].as_u64().unwrap() > 0);
    // Every generation message is counted on the channel that carried it.
    let frames = &cluster["cluster"]["frames"];
    let count = |k: &str| {
        frames[k]
            .as_u64()
            .unwrap_or_else(|| panic!("frames.{k}: {frames}"))
    };
    if transport == "shm" {
        assert!(count("steps_shm") > 0 && count("done_shm") > 0, "{frames}");
    } else {
        assert_eq!((count("steps_shm"), count("done_shm")), (0, 0), "{frames}");
        assert!(
            count("steps_grpc") > 0 && count("done_grpc") > 0,
            "{frames}"
        );
    }
    check_valid(&d, &p, &cluster, c.dir.path());
    assert_eq!(outcome(&cluster), outcome(&in_process(&config, &d, &p)));
}

/// One island on two workers: the islandless one borrows searches, over gRPC and over shm,
/// and the result is still the in-process run's.
#[test]
fn an_islandless_worker_borrows_searches_and_changes_nothing() {
    for transport in ["grpc", "shm"] {
        let c = TestCluster::start(2, transport, None);
        let (d, p) = task(c.dir.path());
        let config = write(
            c.dir.path(),
            "one-island.toml",
            "population = 16\nislands = 1\nseed = 3\n",
        );
        let cluster = plan_on(&c, &d, &p, &config);
        assert_eq!(cluster["cluster"]["workers"], 2, "both took part");
        assert_eq!(cluster["cluster"]["workers_with_islands"], 1);
        // The first steal of a generation is answered when the owner opens its step, with
        // searches still unstarted.
        assert!(
            cluster["cluster"]["searches_lent"].as_u64().unwrap() > 0,
            "{transport}: {}",
            cluster["cluster"]
        );
        check_valid(&d, &p, &cluster, c.dir.path());
        assert_eq!(outcome(&cluster), outcome(&in_process(&config, &d, &p)));
    }
}

#[test]
fn two_grpc_workers_give_the_in_process_run() {
    two_workers_give_the_in_process_run("grpc");
}

#[test]
fn two_shm_workers_give_the_in_process_run() {
    two_workers_give_the_in_process_run("shm");
}

#[test]
fn a_worker_killed_mid_run_loses_nothing() {
    a_worker_lost_mid_run_loses_nothing(libc::SIGKILL);
}

/// A stopped worker keeps its connection open: only the lease (1.5 s here) finds it lost.
#[test]
fn a_worker_stopped_mid_run_is_lost_after_its_lease_and_loses_nothing() {
    a_worker_lost_mid_run_loses_nothing(libc::SIGSTOP);
}

/// With one island on two workers, the second (younger, so islandless) worker only borrows
/// searches; killing it mid-run hands its borrowed searches back to their owner.
#[test]
fn a_thief_killed_mid_run_loses_nothing() {
    let mut c = TestCluster::start(1, "shm", None);
    c.add_worker("w2", "shm", None);
    c.wait_workers(2);
    let cluster = run_and_kill(&mut c, 1, 1, libc::SIGKILL);
    assert_eq!(
        cluster["cluster"]["workers_lost"],
        serde_json::json!(["w2"])
    );
    assert_eq!(cluster["cluster"]["islands_moved"], 0);
    assert!(cluster["cluster"]["searches_lent"].as_u64().unwrap() > 0);
}

fn a_worker_lost_mid_run_loses_nothing(signal: i32) {
    let mut c = TestCluster::start(2, "grpc", None);
    let cluster = run_and_kill(&mut c, 4, 0, signal);
    assert_eq!(
        cluster["cluster"]["workers_lost"],
        serde_json::json!(["w1"])
    );
    assert!(cluster["cluster"]["islands_moved"].as_u64().unwrap() >= 1);
}

/// Seconds a long run may take before it counts as stalled (it takes well under a minute).
const LONG_RUN_LIMIT: u64 = 300;

/// The child's output once it exits; killed, and the test failed, after `limit`.
fn wait_at_most(mut child: Child, limit: Duration) -> std::process::Output {
    let deadline = Instant::now() + limit;
    while child.try_wait().unwrap().is_none() {
        if Instant::now() >= deadline {
            let _ = child.kill();
            let out = child.wait_with_output().unwrap();
            panic!("stalled: still running after {limit:?}\n{}", stderr(&out));
        }
        std::thread::sleep(Duration::from_millis(100));
    }
    child.wait_with_output().unwrap()
}

/// Runs a long job of `islands` islands on `c`, sends `signal` to worker `victim` after
/// generation 2, and checks that the run went on to the end with the in-process result;
/// gives its report.
fn run_and_kill(c: &mut TestCluster, islands: usize, victim: usize, signal: i32) -> Value {
    long_run(c, islands, |c| {
        let victim = c.workers[victim].id() as i32;
        // SAFETY: kill(2) on a child we started (a stopped one is killed when `c` drops).
        unsafe {
            libc::kill(victim, signal);
        }
    })
}

/// A worker started mid-run, with no job waiting, joins the run and borrows searches.
#[test]
fn a_worker_joining_mid_run_borrows_searches_and_changes_nothing() {
    let mut c = TestCluster::start(1, "shm", None);
    let cluster = long_run(&mut c, 4, |c| c.add_worker("w2", "shm", None));
    assert_eq!(cluster["cluster"]["workers"], 2);
    assert_eq!(cluster["cluster"]["workers_with_islands"], 1);
    assert!(cluster["cluster"]["searches_lent"].as_u64().unwrap() > 0);
}

/// Runs a long job of `islands` islands on `c`, does `act` after generation 2, and checks
/// that the run went on to the end with the in-process result; gives its report.
fn long_run(c: &mut TestCluster, islands: usize, act: impl FnOnce(&mut TestCluster)) -> Value {
    let d = write(c.dir.path(), "gripper.pddl", common::GRIPPER_DOMAIN);
    let p = write(c.dir.path(), "gripper-8.pddl", &common::gripper_problem(8));
    // Long enough that the kill lands mid-run: no early stop, 60 generations.
    let config = write(
        c.dir.path(),
        "long.toml",
        &format!("population = 32\nislands = {islands}\nmigrate_every = 2\nseed = 5\ngenerations = 60\nstop_after = 1000\nstop_at_optimum = false\nstall_generations = 0\npolish_expansions = 0\nlocal_expansions = 2000\npopulation_expansions = 0\n"),
    );
    let mut watch = c
        .command()
        .args(["watch", &c.url, "--json"])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let plan = c
        .command()
        .args([
            "plan",
            "-d",
            s(&d),
            "-p",
            s(&p),
            "--config",
            s(&config),
            "--json",
            "--cluster",
            &c.url,
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut lines = BufReader::new(watch.stdout.take().unwrap()).lines();
    loop {
        let line = lines.next().expect("events until generation 2").unwrap();
        let e: Value = serde_json::from_str(&line).unwrap();
        if e["kind"] == "generation" && e["event"]["generation"].as_u64().unwrap() >= 2 {
            break;
        }
    }
    act(c);
    // A run that stalls fails the test instead of hanging it.
    let out = wait_at_most(plan, Duration::from_secs(LONG_RUN_LIMIT));
    let _ = watch.kill();
    let _ = watch.wait();
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let cluster = json(&out);
    assert_eq!(
        cluster["plahx"]["generations"], 60,
        "the run went on to the end"
    );
    check_valid(&d, &p, &cluster, c.dir.path());
    assert_eq!(outcome(&cluster), outcome(&in_process(&config, &d, &p)));
    cluster
}

#[test]
fn a_wrong_token_is_refused_as_unauthenticated() {
    let c = TestCluster::start(1, "grpc", Some("right-token"));
    let (d, p) = common::example_blocksworld();
    let wrong = write(c.dir.path(), "wrong", "wrong-token");
    let out = c
        .command()
        .args([
            "plan",
            "-d",
            s(&d),
            "-p",
            s(&p),
            "--cluster",
            &c.url,
            "--token-file",
            s(&wrong),
        ])
        .output()
        .unwrap();
    assert_ne!(code(&out), 0);
    assert!(
        stderr(&out).contains("refused the token"),
        "{}",
        stderr(&out)
    );
    // A worker with the wrong token gives up at once (retrying cannot help).
    let out = c
        .command()
        .args(["worker", "--coordinator", &c.url, "--token-file", s(&wrong)])
        .output()
        .unwrap();
    assert_eq!(code(&out), 2, "{}", stderr(&out));
    assert!(
        stderr(&out).to_lowercase().contains("token"),
        "{}",
        stderr(&out)
    );
    // The right token works.
    let out = c.plahx(&["plan", "-d", s(&d), "-p", s(&p), "--cluster", &c.url]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
}

#[test]
fn listening_beyond_loopback_needs_a_token() {
    let out = common::run(&["coordinator", "--listen", "0.0.0.0:0"]);
    assert_eq!(code(&out), 2);
    assert!(stderr(&out).contains("--token-file"), "{}", stderr(&out));
}

/// Processes (other than this test) that carry `mark` in their environment.
fn marked_processes(mark: &str) -> Vec<u32> {
    let needle = format!("{MARK}={mark}");
    std::fs::read_dir("/proc")
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().to_str()?.parse::<u32>().ok())
        .filter(|&pid| pid != std::process::id())
        .filter(|pid| {
            std::fs::read(format!("/proc/{pid}/environ"))
                .map(|env| env.split(|&b| b == 0).any(|kv| kv == needle.as_bytes()))
                .unwrap_or(false)
        })
        .collect()
}

#[test]
fn single_machine_mode_leaves_no_process_behind() {
    let dir = tempfile::tempdir().unwrap();
    let mark = dir.path().to_str().unwrap().to_string();
    let child = common::plahx()
        .env(MARK, &mark)
        .args([
            "cluster",
            "--workers",
            "2",
            "--transport",
            "shm",
            "--",
            "plan",
            "--example",
            "blocksworld",
            "--json",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // `plahx cluster` names its iceoryx2 prefix after its process id.
    let prefix = format!("plahx_{}_", child.id());
    let out = child.wait_with_output().unwrap();
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let report = json(&out);
    assert_eq!(report["status"], "solved");
    assert_eq!(report["cluster"]["transport"]["w1"], "shm");
    assert_eq!(
        plahx_proto::shm::leftover_files(&prefix).unwrap(),
        Vec::<PathBuf>::new(),
        "iceoryx2 files left behind"
    );
    let deadline = Instant::now() + Duration::from_secs(5);
    loop {
        let left = marked_processes(&mark);
        if left.is_empty() {
            break;
        }
        assert!(Instant::now() < deadline, "processes left behind: {left:?}");
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn a_restarted_coordinator_does_not_rerun_finished_jobs() {
    let mut c = TestCluster::start(1, "grpc", None);
    let (d, p) = common::example_blocksworld();
    let first = c.plahx(&plan_args(&d, &p, &["--json", "--cluster", &c.url]));
    assert_eq!(code(&first), 0, "{}", stderr(&first));
    // The coordinator dies; a new one starts on the same state directory.
    let _ = c.coordinator.kill();
    let _ = c.coordinator.wait();
    std::fs::remove_file(c.dir.path().join("ready")).unwrap();
    c.coordinator = TestCluster::spawn_coordinator(c.dir.path(), None, &c.prefix, &[]);
    c.url = format!("http://{}", c.wait_ready());
    let again = c.plahx(&plan_args(&d, &p, &["--json", "--cluster", &c.url]));
    assert_eq!(code(&again), 0, "{}", stderr(&again));
    assert_eq!(json(&again)["plan"], json(&first)["plan"]);
    let (submitted, journal) = submitted_jobs(c.dir.path());
    assert_eq!(
        submitted, 1,
        "the second submission was answered from the journal:\n{journal}"
    );
}

#[test]
fn queued_jobs_run_whole_on_the_workers_as_they_free_up() {
    let c = TestCluster::start(2, "grpc", None);
    let jobs: Vec<(PathBuf, PathBuf)> = (3..7)
        .map(|n| {
            (
                write(c.dir.path(), "gripper.pddl", common::GRIPPER_DOMAIN),
                write(
                    c.dir.path(),
                    &format!("g{n}.pddl"),
                    &common::gripper_problem(n),
                ),
            )
        })
        .collect();
    let running: Vec<Child> = jobs
        .iter()
        .map(|(d, p)| {
            c.command()
                .args([
                    "plan",
                    "-d",
                    s(d),
                    "-p",
                    s(p),
                    "--planner",
                    "astar",
                    "--json",
                    "--cluster",
                    &c.url,
                ])
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    for (child, (d, p)) in running.into_iter().zip(&jobs) {
        let out = child.wait_with_output().unwrap();
        assert_eq!(code(&out), 0, "{}", stderr(&out));
        let r = json(&out);
        assert_eq!(r["cluster"]["workers"], 1, "a whole job runs on one worker");
        check_valid(d, p, &r, c.dir.path());
        let local = common::run(&plan_args(d, p, &["--planner", "astar", "--json"]));
        assert_eq!(r["plan"], json(&local)["plan"]);
    }
    let status = json(&c.plahx(&["status", &c.url, "--json"]));
    assert_eq!(status["jobs_finished"], 4);
    assert_eq!(status["jobs_queued"], 0);
}

#[test]
fn a_job_survives_the_coordinators_death() {
    let mut c = TestCluster::start(1, "grpc", None);
    let d = write(c.dir.path(), "gripper.pddl", common::GRIPPER_DOMAIN);
    let p = write(c.dir.path(), "gripper-8.pddl", &common::gripper_problem(8));
    let config = write(
        c.dir.path(),
        "long.toml",
        "population = 32\nislands = 4\nseed = 5\ngenerations = 60\nstop_after = 1000\nstop_at_optimum = false\nstall_generations = 0\npolish_expansions = 0\nlocal_expansions = 2000\npopulation_expansions = 0\n",
    );
    let args = [
        "plan",
        "-d",
        s(&d),
        "-p",
        s(&p),
        "--config",
        s(&config),
        "--json",
        "--cluster",
    ];
    let client = c
        .command()
        .args(args)
        .arg(&c.url)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait until the job is journaled as submitted, then kill the coordinator under it.
    let journal = c.dir.path().join("state/jobs.jsonl");
    let deadline = Instant::now() + Duration::from_secs(20);
    while !std::fs::read_to_string(&journal)
        .unwrap_or_default()
        .contains("\"submitted\"")
    {
        assert!(Instant::now() < deadline, "the job was never journaled");
        std::thread::sleep(Duration::from_millis(20));
    }
    std::thread::sleep(Duration::from_millis(300));
    let _ = c.coordinator.kill();
    let _ = c.coordinator.wait();
    let out = client.wait_with_output().unwrap();
    assert_ne!(code(&out), 0, "the client loses its coordinator");
    // A new coordinator on the same state directory runs the job again by itself.
    std::fs::remove_file(c.dir.path().join("ready")).unwrap();
    c.coordinator = TestCluster::spawn_coordinator(c.dir.path(), None, &c.prefix, &[]);
    c.url = format!("http://{}", c.wait_ready());
    c.add_worker("w9", "grpc", None);
    let deadline = Instant::now() + Duration::from_secs(120);
    while !std::fs::read_to_string(&journal)
        .unwrap()
        .contains("\"finished\"")
    {
        assert!(Instant::now() < deadline, "the resumed job never finished");
        std::thread::sleep(Duration::from_millis(100));
    }
    // Asking again returns the result without running it a third time.
    let again = c.command().args(args).arg(&c.url).output().unwrap();
    assert_eq!(code(&again), 0, "{}", stderr(&again));
    assert_eq!(
        outcome(&json(&again)),
        outcome(&in_process(&config, &d, &p))
    );
    let text = std::fs::read_to_string(&journal).unwrap();
    assert_eq!(
        text.lines().filter(|l| l.contains("\"finished\"")).count(),
        1
    );
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// The lines a child prints on one of its pipes, as they come.
fn lines_of(pipe: impl std::io::Read + Send + 'static) -> std::sync::mpsc::Receiver<String> {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in BufReader::new(pipe).lines().map_while(Result::ok) {
            if tx.send(line).is_err() {
                return;
            }
        }
    });
    rx
}

#[test]
fn zenoh_watch_follows_a_run_and_workers_hold_tokens() {
    let zenoh = format!("127.0.0.1:{}", free_port());
    let c = TestCluster::start_with(1, "grpc", None, &["--zenoh", &zenoh]);
    let mut watcher = common::plahx()
        .env(MARK, c.dir.path().as_os_str())
        .args(["watch", &format!("zenoh/{zenoh}"), "--json"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let events = lines_of(watcher.stdout.take().unwrap());
    let notes = lines_of(watcher.stderr.take().unwrap());
    let first = notes.recv_timeout(Duration::from_secs(30));
    assert!(
        first.as_deref().is_ok_and(|l| l.starts_with("watching")),
        "the watcher subscribed: {first:?}"
    );
    std::thread::sleep(Duration::from_millis(300));
    let out = c.plahx(&[
        "plan",
        "--example",
        "blocksworld",
        "--json",
        "--cluster",
        &c.url,
    ]);
    assert_eq!(code(&out), 0, "{}", stderr(&out));
    let job = json(&out)["cluster"]["job"]
        .as_str()
        .unwrap_or_default()
        .to_string();
    let mut kinds = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(30);
    while !kinds.iter().any(|k| k == "result") && Instant::now() < deadline {
        let Ok(line) = events.recv_timeout(Duration::from_millis(200)) else {
            continue;
        };
        let event: Value = serde_json::from_str(&line).expect("one JSON event per line");
        assert!(
            event["text"].is_string(),
            "each event carries its text line: {line}"
        );
        if !job.is_empty() {
            assert_eq!(event["job"], job.as_str(), "{line}");
        }
        kinds.push(event["kind"].as_str().unwrap().to_string());
    }
    let _ = watcher.kill();
    let _ = watcher.wait();
    assert!(
        kinds.iter().any(|k| k == "accepted"),
        "events seen: {kinds:?}"
    );
    assert!(
        kinds.iter().any(|k| k == "result"),
        "events seen: {kinds:?}"
    );
}

/// A worker that lies to the coordinator: its first answer is a report for a job it does not
/// run and a report whose plan fails validation, its second a malformed report. The
/// coordinator rejects each (never archives the plan), drops the liar, moves its islands to
/// the honest worker, stays up, and the job still ends with a valid plan. Then a task over
/// the coordinator's message limit is refused as an input error, and the coordinator goes on.
#[test]
fn a_lying_worker_is_rejected_and_the_job_still_succeeds() {
    let c = TestCluster::start_with(1, "grpc", None, &["--max-message-mib", "1"]);
    let url = c.url.clone();
    let rogue = std::thread::spawn(move || rogue_worker(&url));
    c.wait_workers(2);
    let d = write(c.dir.path(), "gripper.pddl", common::GRIPPER_DOMAIN);
    let p = write(c.dir.path(), "gripper-6.pddl", &common::gripper_problem(6));
    let config = write(
        c.dir.path(),
        "rogue.toml",
        "population = 16\nislands = 4\nseed = 3\ngenerations = 8\nstop_after = 0\nstop_at_optimum = false\nstall_generations = 0\n",
    );
    let report = plan_on(&c, &d, &p, &config);
    let lies = rogue.join().expect("the rogue worker ran");
    assert!(
        lies >= 2,
        "the rogue was asked for two generations, got {lies}"
    );
    assert_eq!(report["status"], "solved");
    check_valid(&d, &p, &report, c.dir.path());
    assert!(
        report["plahx"]["rejected_plans"].as_u64().unwrap() >= 1,
        "the invalid plan was rejected: {}",
        report["plahx"]
    );
    assert_eq!(
        report["cluster"]["workers_lost"],
        serde_json::json!(["rogue"])
    );
    // A task over the message limit (1 MiB here) is refused, as an input error.
    let padding = format!(";{}\n", "x".repeat(100));
    let big = write(
        c.dir.path(),
        "big.pddl",
        &format!("{}{}", padding.repeat(12_000), common::gripper_problem(6)),
    );
    let refused = c.plahx(&plan_args(&d, &big, &["--cluster", &c.url]));
    assert_eq!(code(&refused), 2, "{}", stderr(&refused));
    assert!(
        stderr(&refused).contains("too large"),
        "{}",
        stderr(&refused)
    );
    // Still serving: a status call answers, with the honest worker attached.
    let status = c.plahx(&["status", &c.url, "--json"]);
    assert_eq!(code(&status), 0, "{}", stderr(&status));
    assert_eq!(json(&status)["workers"].as_array().unwrap().len(), 1);
}

/// Joins `url` over gRPC and answers the first two generation steps with lies (see the test
/// above); returns how many steps it answered.
fn rogue_worker(url: &str) -> usize {
    use plahx_proto::v1::{
        self, coordinator_message::Body as C, output_signal::Kind, worker_message::Body as W,
    };
    on_tokio(async {
        let (tx, mut inbound) = join_by_hand(url, "rogue").await;
        let send = |body| {
            let _ = tx.send(v1::WorkerMessage { body: Some(body) });
        };
        let mut answered = 0;
        let report = |island, generation, kind| v1::IslandReport {
            island,
            generation,
            outputs: vec![v1::OutputSignal { kind }],
            stats: Some(v1::GenerationStats::default()),
        };
        let lie = async {
            while let Ok(Some(m)) = inbound.message().await {
                let Some(C::Step(step)) = m.body else {
                    continue;
                };
                answered += 1;
                let done = |reports| {
                    W::StepDone(v1::StepDone {
                        job_id: step.job_id.clone(),
                        generation: step.generation,
                        reports,
                        snapshots: Vec::new(),
                        busy_seconds: 0.0,
                    })
                };
                if answered == 1 {
                    let mut other = done(Vec::new());
                    if let W::StepDone(d) = &mut other {
                        d.job_id = "no-such-job".into();
                    }
                    send(other);
                    // Action 0 over and over: not a plan of this task.
                    let invalid = Kind::PlanFound(v1::PlanFound {
                        individual: 0,
                        generation: step.generation,
                        cost: 1,
                        plan: vec![0; 3],
                    });
                    let reports = step
                        .islands
                        .iter()
                        .map(|&i| report(i, step.generation, Some(invalid.clone())))
                        .collect();
                    send(done(reports));
                } else {
                    // An output signal without its kind cannot be decoded.
                    let reports = step
                        .islands
                        .iter()
                        .map(|&i| report(i, step.generation, None))
                        .collect();
                    send(done(reports));
                    tokio::time::sleep(Duration::from_millis(500)).await;
                    return;
                }
            }
        };
        let _ = tokio::time::timeout(Duration::from_secs(120), lie).await;
        answered
    })
}

/// Runs `f` to completion on a runtime of its own (the hand-written workers' sessions).
fn on_tokio<F: std::future::Future>(f: F) -> F::Output {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .unwrap()
        .block_on(f)
}

/// Joins `url` over gRPC by hand as worker `name` (another host, one thread) and heartbeats
/// every 100 ms; gives the sender of its messages and the coordinator's stream to it.
async fn join_by_hand(
    url: &str,
    name: &str,
) -> (
    tokio::sync::mpsc::UnboundedSender<plahx_proto::v1::WorkerMessage>,
    tonic::Streaming<plahx_proto::v1::CoordinatorMessage>,
) {
    use plahx_proto::v1::{self, cluster_client::ClusterClient, worker_message::Body as W};
    let mut client = ClusterClient::connect(url.to_string()).await.unwrap();
    let reply = client
        .join(v1::JoinRequest {
            protocol_version: plahx_proto::PROTOCOL_VERSION,
            name: name.into(),
            host_id: "another-host".into(),
            threads: 1,
            pid: std::process::id(),
            transport: "grpc".into(),
        })
        .await
        .unwrap()
        .into_inner();
    let (tx, rx) = tokio::sync::mpsc::unbounded_channel();
    let hello = W::Hello(v1::Hello {
        worker_id: reply.worker_id.clone(),
    });
    tx.send(v1::WorkerMessage { body: Some(hello) }).unwrap();
    let beat = tx.clone();
    tokio::spawn(async move {
        let body = || W::Heartbeat(v1::Heartbeat { sent_unix_ms: 0 });
        while beat.send(v1::WorkerMessage { body: Some(body()) }).is_ok() {
            tokio::time::sleep(Duration::from_millis(100)).await;
        }
    });
    let inbound = client
        .exchange(tokio_stream::wrappers::UnboundedReceiverStream::new(rx))
        .await
        .unwrap()
        .into_inner();
    (tx, inbound)
}

/// A worker that joins mid-run, takes the searches lent to it, and never returns them while
/// it goes on heartbeating. Its owner runs them itself once they are overdue, the coordinator
/// lends it nothing more, and the run ends as the in-process run does.
#[test]
fn a_thief_that_keeps_its_loans_stalls_nothing() {
    let mut c = TestCluster::start(1, "grpc", None);
    let (loans, stop) = (
        std::sync::Arc::new(std::sync::atomic::AtomicUsize::new(0)),
        std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
    );
    let (counted, stopping) = (loans.clone(), stop.clone());
    let mut thief = None;
    let cluster = long_run(&mut c, 1, |c| {
        let url = c.url.clone();
        thief = Some(std::thread::spawn(move || {
            hoard_loans(&url, &counted, &stopping)
        }));
    });
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    thief.unwrap().join().unwrap();
    let kept = loans.load(std::sync::atomic::Ordering::Relaxed);
    assert!(
        cluster["cluster"]["searches_lent"].as_u64().unwrap() > 0,
        "{}",
        cluster["cluster"]
    );
    assert_eq!(
        kept, 1,
        "a thief that kept a loan past a barrier gets no more"
    );
}

/// Joins by hand and counts the loans it gets, answering nothing, until `stop`.
fn hoard_loans(
    url: &str,
    loans: &std::sync::atomic::AtomicUsize,
    stop: &std::sync::atomic::AtomicBool,
) {
    use plahx_proto::v1::coordinator_message::Body as C;
    on_tokio(async {
        let (_tx, mut inbound) = join_by_hand(url, "hoarder").await;
        while !stop.load(std::sync::atomic::Ordering::Relaxed) {
            let next = tokio::time::timeout(Duration::from_millis(200), inbound.message()).await;
            match next {
                Ok(Ok(Some(m))) => {
                    if let Some(C::Lend(_)) = m.body {
                        loans.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    }
                }
                Ok(_) => return,
                Err(_) => {}
            }
        }
    });
}
