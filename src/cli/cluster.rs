//! `plahx cluster --workers N -- plan …` (or `-- solve …`): the single-machine mode. It starts a coordinator
//! and N workers as child processes of this one, runs the command against them, then stops
//! and reaps them all. Children die with this process (PR_SET_PDEATHSIG), run in their own
//! process group (a Ctrl-C at the terminal reaches the command, which cancels its job, not
//! the daemons), and get SIGTERM, then SIGKILL after a grace period, at the end.

use super::Exit;
use clap::Args;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
#[command(after_help = "\
Example:
  plahx cluster --workers 2 -- plan --example blocksworld
  plahx cluster --workers 2 --transport grpc -- plan -d domain.pddl -p problem.pddl --json
  plahx cluster --workers 2 -- solve --domain hanoi --llm-url http://127.0.0.1:8080/v1 \"TASK\"

The command after `--` is a `plahx` subcommand that takes --cluster (plan, solve); it is run \
with --cluster pointing at the coordinator started here. The model flags of `solve` (--llm, \
--model-path, --llm-url, --model, --api-key-env, --llm-timeout, --context, --llm-threads, \
--no-cache, --no-prefix-reuse) go to the coordinator, which translates. Its exit code is this \
command's.")]
pub struct ClusterArgs {
    /// Worker processes to start.
    #[arg(long, default_value_t = 2, value_name = "N")]
    workers: usize,
    /// How the workers' generation messages travel: shm (iceoryx2 shared memory) or grpc.
    #[arg(long, default_value = "shm", value_parser = ["grpc", "shm"])]
    transport: String,
    /// Threads per worker [default: 1].
    #[arg(long, default_value_t = 1, value_name = "N")]
    threads: usize,
    /// Keep the coordinator's journal here (default: a temporary directory).
    #[arg(long, value_name = "DIR")]
    state_dir: Option<PathBuf>,
    /// The command to run against the cluster, after `--`.
    #[arg(last = true, required = true, value_name = "COMMAND")]
    command: Vec<String>,
}

/// Child processes stopped and reaped when dropped, whatever happened before.
struct Children(Vec<(String, Child)>);

impl Children {
    fn spawn(&mut self, what: &str, cmd: &mut Command) -> Result<(), String> {
        // SAFETY: the closure runs in the child between fork and exec and only calls
        // async-signal-safe functions (prctl, getppid, _exit).
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
                if libc::getppid() == 1 {
                    libc::_exit(1);
                }
                Ok(())
            });
        }
        let child = cmd
            .process_group(0)
            .stdin(Stdio::null())
            .spawn()
            .map_err(|e| format!("cannot start the {what}: {e}"))?;
        self.0.push((what.to_string(), child));
        Ok(())
    }

    /// Exited children, with their status.
    fn exited(&mut self) -> Option<String> {
        self.0.iter_mut().find_map(|(what, c)| match c.try_wait() {
            Ok(Some(status)) => Some(format!("the {what} exited ({status})")),
            _ => None,
        })
    }

    /// Stops the workers first (they leave cleanly), then the coordinator.
    fn stop(&mut self) {
        let mut order: Vec<usize> = (0..self.0.len()).collect();
        order.sort_by_key(|&i| self.0[i].0 == "coordinator");
        let (workers, coordinator): (Vec<usize>, Vec<usize>) = order
            .into_iter()
            .partition(|&i| self.0[i].0 != "coordinator");
        self.terminate(&workers);
        self.terminate(&coordinator);
        self.0.clear();
    }

    fn terminate(&mut self, which: &[usize]) {
        for &i in which {
            // SAFETY: kill with a pid we spawned and have not reaped yet.
            unsafe {
                libc::kill(self.0[i].1.id() as i32, libc::SIGTERM);
            }
        }
        let deadline = Instant::now() + Duration::from_secs(5);
        for &i in which {
            let (what, c) = &mut self.0[i];
            loop {
                match c.try_wait() {
                    Ok(Some(_)) | Err(_) => break,
                    Ok(None) if Instant::now() >= deadline => {
                        tracing::warn!("{what} did not stop in time; killing it");
                        let _ = c.kill();
                        let _ = c.wait();
                        break;
                    }
                    Ok(None) => std::thread::sleep(Duration::from_millis(20)),
                }
            }
        }
    }
}

impl Drop for Children {
    fn drop(&mut self) {
        self.stop();
    }
}

fn wait_for_file(
    path: &Path,
    children: &mut Children,
    timeout: Duration,
) -> Result<String, String> {
    let deadline = Instant::now() + timeout;
    loop {
        if let Ok(text) = std::fs::read_to_string(path) {
            if text.ends_with('\n') {
                return Ok(text.trim().to_string());
            }
        }
        if let Some(why) = children.exited() {
            return Err(why);
        }
        if Instant::now() >= deadline {
            return Err(format!(
                "the coordinator did not start within {} s",
                timeout.as_secs()
            ));
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

fn wait_for_workers(
    url: &str,
    n: usize,
    children: &mut Children,
    timeout: Duration,
) -> Result<(), String> {
    let deadline = Instant::now() + timeout;
    let rt = super::daemon::runtime();
    loop {
        let count = rt.block_on(async {
            let mut c = super::client::jobs_client(url, None).await.ok()?;
            c.status(plahx_proto::v1::StatusRequest {})
                .await
                .ok()
                .map(|r| r.into_inner().workers.len())
        });
        if count.is_some_and(|c| c >= n) {
            return Ok(());
        }
        if let Some(why) = children.exited() {
            return Err(why);
        }
        if Instant::now() >= deadline {
            return Err(format!(
                "{n} workers did not join within {} s",
                timeout.as_secs()
            ));
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

pub fn run(a: ClusterArgs) -> Exit {
    if a.workers == 0 {
        eprintln!("error: --workers must be at least 1");
        return Exit::InputError;
    }
    if !matches!(
        a.command.first().map(String::as_str),
        Some("plan" | "solve")
    ) {
        eprintln!(
            "error: the command after `--` must be `plan …` or `solve …` (got `{}`)",
            a.command.join(" ")
        );
        return Exit::InputError;
    }
    match run_cluster(&a) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: cluster: {e}");
            Exit::Failure
        }
    }
}

/// A coordinator and workers started by this process (`plahx cluster`, `plahx sweep`), stopped
/// and reaped when dropped.
pub struct LocalCluster {
    children: Children,
    pub url: String,
    /// The cluster's iceoryx2 prefix.
    prefix: String,
    // Holds the ready file (and the default state directory) until the daemons are gone.
    _scratch: tempfile::TempDir,
}

impl LocalCluster {
    /// Starts the coordinator (journal in `state_dir`, default a temporary directory) and
    /// `workers` workers of `threads` threads each, and waits until all have joined.
    pub fn start(
        workers: usize,
        transport: &str,
        threads: usize,
        state_dir: Option<&Path>,
    ) -> Result<LocalCluster, String> {
        LocalCluster::start_with(workers, transport, threads, state_dir, &[])
    }

    /// [`start`](Self::start) with further `plahx coordinator` flags.
    pub fn start_with(
        workers: usize,
        transport: &str,
        threads: usize,
        state_dir: Option<&Path>,
        coordinator_flags: &[&str],
    ) -> Result<LocalCluster, String> {
        let exe =
            std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
        let scratch =
            tempfile::tempdir().map_err(|e| format!("cannot create a temporary directory: {e}"))?;
        let ready = scratch.path().join("coordinator.addr");
        let state_dir = state_dir.map_or_else(|| scratch.path().join("state"), Path::to_path_buf);
        let prefix = format!("plahx_{}_", std::process::id());
        let mut children = Children(Vec::new());
        children.spawn(
            "coordinator",
            Command::new(&exe)
                .args(["coordinator", "--listen", "127.0.0.1:0", "--ready-file"])
                .arg(&ready)
                .arg("--state-dir")
                .arg(&state_dir)
                .args(["--shm-prefix", &prefix])
                .args(["--zenoh", "127.0.0.1:0"])
                .args(coordinator_flags),
        )?;
        let addr = wait_for_file(&ready, &mut children, Duration::from_secs(30))?;
        let url = format!("http://{addr}");
        for i in 1..=workers {
            let threads = threads.to_string();
            children.spawn(
                &format!("worker w{i}"),
                Command::new(&exe).args([
                    "worker",
                    "--coordinator",
                    &url,
                    "--name",
                    &format!("w{i}"),
                    "--transport",
                    transport,
                    "--threads",
                    &threads,
                ]),
            )?;
        }
        wait_for_workers(&url, workers, &mut children, Duration::from_secs(60))?;
        Ok(LocalCluster {
            children,
            url,
            prefix,
            _scratch: scratch,
        })
    }

    /// Why the cluster is no longer whole (a daemon exited), if it is not.
    pub fn exited(&mut self) -> Option<String> {
        self.children.exited()
    }

    /// Stops the workers, then the coordinator (also done on drop), then removes what a
    /// killed daemon left in shared memory (the coordinator removes its prefix at a clean
    /// stop).
    pub fn stop(&mut self) {
        self.children.stop();
        remove_shared_memory(&self.prefix);
    }
}

impl Drop for LocalCluster {
    fn drop(&mut self) {
        self.stop();
    }
}

fn remove_shared_memory(prefix: &str) {
    match plahx_proto::shm::ShmConfig::new(prefix).map(|c| plahx_proto::shm::remove_prefix(&c)) {
        Ok(Ok(_)) => {}
        Ok(Err(e)) | Err(e) => eprintln!("warning: shared memory under {prefix}: {e}"),
    }
}

/// Splits a `solve …` command into its own arguments and the model flags the coordinator
/// takes (`--flag value` and `--flag=value` both); arguments after a bare `--` are the
/// task's words and stay.
///
/// ```text
/// solve -d blocks --llm oracle TEXT  →  (solve -d blocks TEXT, --llm oracle)
/// ```
fn split_model_flags(command: &[String]) -> (Vec<String>, Vec<String>) {
    let (mut own, mut model) = (Vec::new(), Vec::new());
    let mut args = command.iter();
    while let Some(arg) = args.next() {
        if arg == "--" {
            own.push(arg.clone());
            own.extend(args.by_ref().cloned());
            break;
        }
        let name = arg.split('=').next().unwrap_or(arg);
        match super::llm::MODEL_FLAGS.iter().find(|(f, _)| *f == name) {
            Some((_, takes_value)) => {
                model.push(arg.clone());
                if *takes_value && !arg.contains('=') {
                    model.extend(args.next().cloned());
                }
            }
            None => own.push(arg.clone()),
        }
    }
    (own, model)
}

fn run_cluster(a: &ClusterArgs) -> Result<Exit, String> {
    let exe = std::env::current_exe().map_err(|e| format!("cannot find this executable: {e}"))?;
    let (command, coordinator_flags) = if a.command[0] == "solve" {
        split_model_flags(&a.command)
    } else {
        (a.command.clone(), Vec::new())
    };
    let coordinator_flags: Vec<&str> = coordinator_flags.iter().map(String::as_str).collect();
    let mut cluster = LocalCluster::start_with(
        a.workers,
        &a.transport,
        a.threads,
        a.state_dir.as_deref(),
        &coordinator_flags,
    )?;
    let url = cluster.url.clone();
    eprintln!(
        "cluster: coordinator at {url}, {} workers over {}",
        a.workers, a.transport
    );
    // The command runs in this process group: a Ctrl-C reaches it (it cancels its job), and
    // this process waits for it instead of dying.
    let _ = ctrlc::set_handler(|| {});
    let status = Command::new(&exe)
        .args(&command)
        .args(["--cluster", &url])
        .status()
        .map_err(|e| format!("cannot run the command: {e}"))?;
    cluster.stop();
    Ok(match status.code() {
        Some(0) => Exit::Success,
        Some(1) => Exit::Failure,
        Some(2) => Exit::InputError,
        Some(3) => Exit::TranslationFailed,
        Some(10) => Exit::Unsolvable,
        Some(12) => Exit::NoPlanIncomplete,
        Some(21) => Exit::NodeLimit,
        Some(22) => Exit::MemoryLimit,
        Some(23) => Exit::TimeLimit,
        Some(130) | None => Exit::Interrupted,
        Some(_) => Exit::Failure,
    })
}

#[cfg(test)]
mod tests {
    use super::split_model_flags;

    fn words(s: &str) -> Vec<String> {
        s.split(' ').map(String::from).collect()
    }

    #[test]
    fn model_flags_of_a_solve_go_to_the_coordinator_and_the_task_words_stay() {
        let (own, model) = split_model_flags(&words(
            "solve -d blocks --llm oracle --shots 2 --llm-url=http://h/v1 --no-cache --json -- --llm",
        ));
        assert_eq!(own, words("solve -d blocks --shots 2 --json -- --llm"));
        assert_eq!(
            model,
            words("--llm oracle --llm-url=http://h/v1 --no-cache")
        );
    }
}
