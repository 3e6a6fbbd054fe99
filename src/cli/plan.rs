//! `plahx plan`.

use super::{interrupt_flag, load_task_sources, Exit, EXIT_CODES_HELP};
use crate::examples;
use clap::Args;
use plahx_core::ground::{ground_with, GroundOptions};
use plahx_core::heuristic::HeuristicKind;
use plahx_core::pddl::SourceFile;
use plahx_core::plahx::{
    BoundSharing, ConflictMode, Effort, LocalSearch, MigrationMode, PlahxConfig, RunLimits,
    Seeding, SubspaceLimit, Topology, Variation,
};
use plahx_core::plan::format_plan;
use plahx_core::planner::{plahx_and_validate, search_and_validate, Algorithm, PlanReport, Status};
use plahx_core::search::{LimitKind, Limits, SearchOptions};
use std::path::PathBuf;
use std::time::{Duration, Instant};

#[derive(Args, Debug)]
#[command(after_help = EXIT_CODES_HELP)]
pub struct PlanArgs {
    /// PDDL domain file.
    #[arg(
        long,
        short = 'd',
        required_unless_present = "example",
        requires = "problem"
    )]
    domain: Option<PathBuf>,
    /// PDDL problem file.
    #[arg(
        long,
        short = 'p',
        required_unless_present = "example",
        requires = "domain"
    )]
    problem: Option<PathBuf>,
    /// Plan a bundled task instead of files (`--example list` shows them).
    #[arg(long, conflicts_with_all = ["domain", "problem"])]
    example: Option<String>,
    /// Planner: plahx (the population search over action subspaces), astar or gbfs (one
    /// search over all actions).
    #[arg(long, default_value = "plahx", value_parser = ["plahx", "astar", "gbfs"])]
    planner: String,
    /// Heuristic of astar/gbfs: ff (hFF), add (hadd), max (hmax) and lmcut (LM-cut), both
    /// admissible (optimal plans with astar), goalcount, blind. plahx always uses hFF.
    #[arg(long, default_value = "ff")]
    heuristic: HeuristicKind,
    /// Time limit in seconds (plahx: the whole run, population and fallback).
    #[arg(long, value_name = "S")]
    time_limit: Option<f64>,
    /// Maximum number of expansions (astar/gbfs; ignored by plahx, whose effort is set by
    /// --local-expansions and --population-expansions).
    #[arg(long, value_name = "N")]
    node_limit: Option<u64>,
    /// Approximate search memory limit in MiB (astar/gbfs).
    #[arg(long, value_name = "MIB")]
    memory_limit: Option<usize>,
    /// Write the plan to FILE (IPC format) instead of standard output.
    #[arg(long, value_name = "FILE")]
    out: Option<PathBuf>,
    /// Print one JSON object with the plan and statistics on standard output.
    #[arg(long)]
    json: bool,
    /// Run on a PLAHX cluster: submit to the coordinator at URL (the islands run on its
    /// workers; output as without it, and `--json` adds a `cluster` object).
    #[arg(long, value_name = "URL", help_heading = "Cluster")]
    cluster: Option<String>,
    /// File whose first line is the cluster's token (with --cluster).
    #[arg(
        long,
        value_name = "FILE",
        requires = "cluster",
        help_heading = "Cluster"
    )]
    token_file: Option<PathBuf>,
    /// With --cluster: spread the islands over the free workers (always), run the job whole
    /// on one worker (never), or let the coordinator decide from the task's size and its
    /// queue (auto, what sweeps use).
    #[arg(long, default_value = "always", value_parser = ["auto", "always", "never"], help_heading = "Cluster")]
    spread: String,
    /// Keep ground actions whose preconditions are mutex (see `plahx ground`), to measure
    /// what the pruning buys.
    #[arg(long)]
    no_mutex_pruning: bool,
    #[command(flatten)]
    plahx: PlahxFlags,
}

/// The PLAHX parameters (the paper's Table 5 and this implementation's additions). A flag
/// overrides the `--config` file, which overrides the defaults (or, with `--paper`, the
/// paper's configuration).
#[derive(Args, Debug, Default)]
#[command(next_help_heading = "PLAHX (--planner plahx)")]
pub(crate) struct PlahxFlags {
    /// The pure method of the paper: every Table 5 default, random seeding, the paper's
    /// variation, A* in every subspace, fixed budgets, no stall stop, no fallback, no
    /// polishing. Without it, plahx runs as an anytime planner (see DESIGN.md, "PLAHX at
    /// scale").
    #[arg(long)]
    paper: bool,
    /// Initial genomes: guided (from the relaxed plan of s_I and LM-cut landmarks) or random
    /// (the paper) [default: guided].
    #[arg(long, value_name = "S", value_parser = ["guided", "random"])]
    seeding: Option<String>,
    /// Offspring: directed (failed members grow by missing relaxed-plan actions, plans
    /// recombine) or paper [default: directed].
    #[arg(long, value_name = "V", value_parser = ["directed", "paper"])]
    variation: Option<String>,
    /// Search inside a subspace: anytime (GBFS with preferred operators until a plan exists,
    /// then A* and f_global-bounded GBFS in turn) or astar (the paper) [default: anytime].
    #[arg(long, value_name = "S", value_parser = ["anytime", "astar"])]
    local_search: Option<String>,
    /// Budgets: scaled (with hFF(s_I); the expansion flags are floors) or fixed
    /// [default: scaled].
    #[arg(long, value_name = "E", value_parser = ["scaled", "fixed"])]
    effort: Option<String>,
    /// Stop after N generations without a cheaper plan once one exists, 0 = never
    /// [default: 1].
    #[arg(long, value_name = "N")]
    stall_generations: Option<usize>,
    /// When no plan exists after N generations, each island's last member takes the genome
    /// of a greedy probe's plan (GBFS over all actions, one local budget), 0 = never
    /// [default: 4; paper: 0].
    #[arg(long, value_name = "N")]
    rescue_after: Option<u32>,
    /// Keep redundant plan steps (no greedy action elimination before archiving).
    #[arg(long)]
    no_elimination: bool,
    /// Once a plan exists, every member searches under f_global to improve it, including
    /// those that have not found a plan yet (by default these keep looking for a first one
    /// with GBFS and the full local budget) [paper: on].
    #[arg(long)]
    no_seeking: bool,
    /// TOML file with any of the keys below (snake_case), e.g. `population = 6`.
    #[arg(long, value_name = "FILE")]
    pub(crate) config: Option<PathBuf>,
    /// N_pop: population size [paper: 20].
    #[arg(long, value_name = "N")]
    pop: Option<usize>,
    /// l_max: the largest subspace genome, `half` = ⌊|A|/2⌋ [paper: half].
    #[arg(long, value_name = "N|half")]
    max_subspace: Option<SubspaceLimit>,
    /// M: maximum generations [paper: 100].
    #[arg(long, value_name = "M")]
    generations: Option<usize>,
    /// N_stop: stop when the archive holds this many plans, 0 = never [default: 0, an anytime
    /// run; paper: 2].
    #[arg(long, value_name = "N")]
    stop_after: Option<usize>,
    /// p_mut = BASE + (M − m)/(DIVISOR·M): the base [paper: 0.05].
    #[arg(long, value_name = "P")]
    mutation_base: Option<f64>,
    /// p_mut's divisor [paper: 10].
    #[arg(long, value_name = "D")]
    mutation_divisor: Option<f64>,
    /// ρ = RHO0·e^(−DECAY·m): the magnitude [paper: 0.1].
    #[arg(long, value_name = "R")]
    rho0: Option<f64>,
    /// ρ's decay per generation [paper: 0.025].
    #[arg(long, value_name = "D")]
    rho_decay: Option<f64>,
    /// τ, the penalty's decay rate [paper: 200].
    #[arg(long, value_name = "T")]
    tau: Option<f64>,
    /// ℓ_b, the lowest compatibility weight [paper: 0.1].
    #[arg(long, value_name = "W")]
    weight_floor: Option<f64>,
    /// Sub-populations with ring migration [default: 1].
    #[arg(long, value_name = "K")]
    islands: Option<usize>,
    /// Migrate every K generations [default: 5].
    #[arg(long, value_name = "K")]
    migrate_every: Option<usize>,
    /// Individuals per migration, the sender's best [default: 1].
    #[arg(long, value_name = "N")]
    migrants: Option<usize>,
    /// At most N arriving migrants replace the receiver's worst, each only if better
    /// [default: 1].
    #[arg(long, value_name = "N")]
    replace_rate: Option<usize>,
    /// Migration topology: ring or full (free-form edges: `topology = { edges = [[0, 1]] }`
    /// in --config) [default: ring].
    #[arg(long, value_name = "T", value_parser = ["ring", "full"])]
    topology: Option<String>,
    /// p2p (one neighbour per migration, in turn) or broadcast (all neighbours)
    /// [default: p2p].
    #[arg(long, value_name = "M", value_parser = ["p2p", "broadcast"])]
    migration: Option<String>,
    /// Random seed [default: 0].
    #[arg(long, value_name = "S")]
    seed: Option<u64>,
    /// Threads for local searches [default: 1].
    #[arg(long, value_name = "N")]
    threads: Option<usize>,
    /// Expansion budget of one local search [default: 10000].
    #[arg(long, value_name = "N")]
    local_expansions: Option<u64>,
    /// Expansion budget of the whole population phase, 0 = none [default: 200000].
    #[arg(long, value_name = "N")]
    population_expansions: Option<u64>,
    /// When local searches see each other's plans: generation (bound fixed per generation,
    /// thread-independent) or immediate [default: generation].
    #[arg(long, value_name = "WHEN", value_parser = ["generation", "immediate"])]
    bound_sharing: Option<String>,
    /// Expansion budget of the polishing search, which looks for a plan cheaper than the
    /// population's unless that one is proven optimal [default: 100000].
    #[arg(long, value_name = "N")]
    polish_expansions: Option<u64>,
    /// No polishing: return the population's best plan as the paper does.
    #[arg(long)]
    no_polish: bool,
    /// Do not fall back to a full-space search when M generations find nothing.
    #[arg(long)]
    no_fallback: bool,
    /// Switch the conflict recorder off (all compatibilities stay 1).
    #[arg(long)]
    no_conflicts: bool,
}

impl PlahxFlags {
    pub(crate) fn config(&self) -> Result<PlahxConfig, String> {
        let base = self.paper.then(PlahxConfig::paper);
        let mut c = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
                // The file may also hold the translation stage's keys (`plahx solve`).
                let (plan, _) = super::llm::split_config(&text)
                    .map_err(|e| format!("{}: {e}", path.display()))?;
                PlahxConfig::from_toml_over(&plan, base)
                    .map_err(|e| format!("{}: {e}", path.display()))?
            }
            None => base.unwrap_or_default(),
        };
        macro_rules! set {
            ($($flag:ident => $field:ident),*) => { $( if let Some(v) = self.$flag { c.$field = v; } )* };
        }
        set!(pop => population, max_subspace => max_subspace, generations => generations,
             stop_after => stop_after, mutation_base => mutation_base,
             mutation_divisor => mutation_divisor, rho0 => rho0, rho_decay => rho_decay, tau => tau,
             weight_floor => weight_floor, islands => islands, migrate_every => migrate_every,
             migrants => migrants, replace_rate => replace_rate, seed => seed, threads => threads,
             local_expansions => local_expansions, population_expansions => population_expansions,
             polish_expansions => polish_expansions, stall_generations => stall_generations,
             rescue_after => rescue_after);
        self.set_strategies(&mut c);
        if let Some(b) = &self.bound_sharing {
            c.bound_sharing = if b == "immediate" {
                BoundSharing::Immediate
            } else {
                BoundSharing::Generation
            };
        }
        if self.no_elimination {
            c.eliminate_redundant = false;
        }
        if self.no_seeking {
            c.keep_seeking = false;
        }
        if self.no_fallback {
            c.fallback = false;
        }
        if self.no_polish {
            c.polish_expansions = 0;
        }
        if self.no_conflicts {
            c.conflicts = ConflictMode::Off;
        }
        if let Some(t) = &self.topology {
            c.topology = match t.as_str() {
                "full" => Topology::Full,
                _ => Topology::Ring,
            };
        }
        if let Some(m) = &self.migration {
            c.migration = if m == "broadcast" {
                MigrationMode::Broadcast
            } else {
                MigrationMode::P2p
            };
        }
        c.check().map_err(|e| e.to_string())?;
        Ok(c)
    }

    /// The strategy switches this implementation adds to the paper (clap restricts values).
    fn set_strategies(&self, c: &mut PlahxConfig) {
        if let Some(s) = &self.seeding {
            c.seeding = if s == "random" {
                Seeding::Random
            } else {
                Seeding::Guided
            };
        }
        if let Some(v) = &self.variation {
            c.variation = if v == "paper" {
                Variation::Paper
            } else {
                Variation::Directed
            };
        }
        if let Some(l) = &self.local_search {
            c.local_search = if l == "astar" {
                LocalSearch::Astar
            } else {
                LocalSearch::Anytime
            };
        }
        if let Some(e) = &self.effort {
            c.effort = if e == "fixed" {
                Effort::Fixed
            } else {
                Effort::Scaled
            };
        }
    }
}

pub fn run(a: PlanArgs) -> Exit {
    let started = Instant::now();
    let sources = match &a.example {
        Some(name) => match examples::find(name) {
            Some(e) => Ok((
                SourceFile::new(format!("<example {}>/domain.pddl", e.name), e.domain),
                SourceFile::new(format!("<example {}>/problem.pddl", e.name), e.problem),
            )),
            None => {
                if name != "list" {
                    eprintln!("error: unknown example `{name}`");
                }
                eprintln!("bundled examples:");
                for e in examples::EXAMPLES {
                    eprintln!("  {:<14} {}", e.name, e.about);
                }
                return if name == "list" {
                    Exit::Success
                } else {
                    Exit::InputError
                };
            }
        },
        None => read_sources(a.domain.as_ref().unwrap(), a.problem.as_ref().unwrap()),
    };
    let (dsrc, psrc) = match sources {
        Ok(s) => s,
        Err(e) => return e,
    };
    let lifted = load_task_sources(&dsrc, &psrc);
    let lifted = match lifted {
        Ok(t) => t,
        Err(e) => return e,
    };
    let plahx_config = if a.planner == "plahx" {
        match a.plahx.config() {
            Ok(c) => Some(c),
            Err(e) => {
                eprintln!("error: {e}");
                return Exit::InputError;
            }
        }
    } else {
        None
    };
    let cancel = interrupt_flag();
    if let Some(url) = &a.cluster {
        return on_cluster(&a, url, &dsrc, &psrc, &lifted, plahx_config, cancel);
    }
    let task = ground_with(
        &lifted,
        &GroundOptions {
            mutex_pruning: !a.no_mutex_pruning,
            ..GroundOptions::default()
        },
    );
    tracing::info!(
        actions = task.stats.actions,
        facts = task.stats.facts,
        seconds = task.stats.seconds,
        "grounded"
    );
    let report = match plahx_config {
        Some(config) => {
            let limits = RunLimits {
                time: a.time_limit.map(Duration::from_secs_f64),
                cancel: Some(cancel),
            };
            match plahx_and_validate(&lifted, &task, &config, &limits, started) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: {e}");
                    return Exit::InputError;
                }
            }
        }
        None => {
            let algorithm: Algorithm = a.planner.parse().expect("clap restricts the values");
            let options = SearchOptions {
                limits: Limits {
                    time: a.time_limit.map(Duration::from_secs_f64),
                    expansions: a.node_limit,
                    memory_bytes: a.memory_limit.map(|m| m << 20),
                },
                cancel: Some(cancel),
                preferred_operators: algorithm == Algorithm::Gbfs,
                ..SearchOptions::default()
            };
            search_and_validate(&lifted, &task, algorithm, a.heuristic, &options, started)
        }
    };
    emit(&a, &report)
}

fn read_sources(
    domain: &std::path::Path,
    problem: &std::path::Path,
) -> Result<(SourceFile, SourceFile), Exit> {
    let d = SourceFile::read(domain).map_err(|e| {
        super::report(&e);
        Exit::InputError
    })?;
    let p = SourceFile::read(problem).map_err(|e| {
        super::report(&e);
        Exit::InputError
    })?;
    Ok((d, p))
}

/// `plan --cluster URL`: the job runs on the cluster; the plan is validated here again
/// before it is printed.
fn on_cluster(
    a: &PlanArgs,
    url: &str,
    d: &SourceFile,
    p: &SourceFile,
    lifted: &plahx_core::pddl::LiftedTask,
    config: Option<PlahxConfig>,
    cancel: std::sync::Arc<std::sync::atomic::AtomicBool>,
) -> Exit {
    let token = match super::daemon::token(&a.token_file) {
        Ok(t) => t,
        Err(e) => return e,
    };
    let spec = plahx_proto::v1::JobSpec {
        domain_name: d.name().to_string(),
        domain_pddl: d.text().to_string(),
        problem_name: p.name().to_string(),
        problem_pddl: p.text().to_string(),
        planner: a.planner.clone(),
        config_toml: config
            .map(|c| toml::to_string(&c).expect("configs serialise"))
            .unwrap_or_default(),
        heuristic: a.heuristic.to_string(),
        time_limit_s: a.time_limit,
        node_limit: a.node_limit,
        spread: a.spread.clone(),
        no_mutex_pruning: a.no_mutex_pruning,
        memory_limit_mib: a.memory_limit.map(|m| m as u64),
    };
    match super::client::submit(url, token, spec, cancel) {
        Ok(mut result) => {
            if result.report.status == Status::Solved {
                plahx_core::planner::accept_plan(
                    lifted,
                    result.report.plan.clone(),
                    &mut result.report,
                );
                if result.report.status != Status::Solved {
                    result.json["status"] = serde_json::json!("internal_error");
                }
            }
            emit_with(a, &result.report, Some(&result.json))
        }
        Err(e) => e.report(),
    }
}

fn emit(a: &PlanArgs, r: &PlanReport) -> Exit {
    emit_with(a, r, None)
}

/// Prints a report; `json`, when given, is what `--json` prints instead of the report alone
/// (the cluster's report with its `cluster` object).
fn emit_with(a: &PlanArgs, r: &PlanReport, json: Option<&serde_json::Value>) -> Exit {
    let exit = match r.status {
        Status::Solved => Exit::Success,
        Status::Unsolvable => Exit::Unsolvable,
        Status::NoPlan => Exit::NoPlanIncomplete,
        Status::Limit => match r.limit {
            Some(LimitKind::Nodes) => Exit::NodeLimit,
            Some(LimitKind::Memory) => Exit::MemoryLimit,
            _ => Exit::TimeLimit,
        },
        Status::Cancelled => Exit::Interrupted,
        Status::InternalError => Exit::Failure,
    };
    if r.status == Status::Solved {
        let text = format_plan(&r.plan);
        if let Some(path) = &a.out {
            if let Err(e) = std::fs::write(path, &text) {
                eprintln!("error: cannot write {}: {e}", path.display());
                return Exit::Failure;
            }
        } else if !a.json {
            print!("{text}");
        }
    }
    if a.json {
        match json {
            Some(v) => println!("{v}"),
            None => println!("{}", serde_json::to_string(r).expect("reports serialise")),
        }
    } else {
        let what = match r.status {
            Status::Solved => format!("solved: plan of length {} (validated)", r.length),
            Status::Unsolvable => format!(
                "unsolvable: {}",
                r.reason.as_deref().unwrap_or("proved by exhaustive search")
            ),
            Status::NoPlan => "no plan found (incomplete configuration)".into(),
            Status::Limit => format!(
                "stopped: {:?} limit reached",
                r.limit.unwrap_or(LimitKind::Time)
            ),
            Status::Cancelled => "interrupted".into(),
            Status::InternalError => {
                format!("internal error: {}", r.reason.as_deref().unwrap_or(""))
            }
        };
        eprintln!("{what}");
        if let Some(p) = &r.plahx {
            let source = match &p.source {
                Some(plahx_core::plahx::PlanSource::Population {
                    island,
                    individual,
                    generation,
                }) => {
                    format!("island {island}, individual {individual}, generation {generation}")
                }
                Some(plahx_core::plahx::PlanSource::Fallback) => "the full-space fallback".into(),
                Some(plahx_core::plahx::PlanSource::Polish) => "the polishing search".into(),
                Some(plahx_core::plahx::PlanSource::Probe) => {
                    "the greedy probe (the population found no cheaper plan)".into()
                }
                None => "nobody".into(),
            };
            eprintln!(
                "plahx: plan from {source}; {} generations, {} local searches (+{} answered by the memo, {} skipped at the stop), stop: {:?}",
                p.generations, p.local_searches, p.local_searches_memoised, p.local_searches_skipped, p.stop_reason
            );
            eprintln!(
                "plahx: |A| = {}, critical {}, |A^(i)| mean {:.1} max {}, |Ā^(i)| mean {:.1}, PSCR {:.3}, archive {}, f_global {:?}, cpu {:.3}s",
                p.ground_actions,
                p.critical_actions,
                p.subspace_mean,
                p.subspace_max,
                p.effective_space_mean,
                p.pscr,
                p.archive_size,
                p.f_global.iter().map(|b| b.value).collect::<Vec<_>>(),
                p.cpu_seconds
            );
        }
        eprintln!(
            "|A| = {}, |F| = {}; expanded {}, generated {}, evaluated {}; grounding {:.3}s, search {:.3}s, total {:.3}s",
            r.ground_actions,
            r.ground_facts,
            r.expanded,
            r.generated,
            r.evaluated,
            r.grounding_seconds,
            r.search_seconds,
            r.total_seconds
        );
        if let Some(line) = json.and_then(|v| cluster_line(&v["cluster"])) {
            eprintln!("{line}");
        }
    }
    exit
}

/// What the cluster did, in one line: its workers and their transports, the searches lent,
/// the messages and the barrier wait (`None` without a `cluster` object).
fn cluster_line(c: &serde_json::Value) -> Option<String> {
    let transports = c["transport"].as_object()?;
    let workers: Vec<String> = transports
        .iter()
        .map(|(name, t)| format!("{name} {}", t.as_str().unwrap_or("?")))
        .collect();
    let n = |k: &str| c[k].as_u64().unwrap_or(0);
    if n("workers_with_islands") == 0 {
        return Some(format!(
            "cluster: the job ran whole on {}",
            workers.join(", ")
        ));
    }
    Some(format!(
        "cluster: workers {} ({} with islands); {} searches lent; {} messages sent, {} received; barrier wait {:.3}s",
        workers.join(", "),
        n("workers_with_islands"),
        n("searches_lent"),
        n("messages_sent"),
        n("messages_received"),
        c["barrier_wait_seconds"].as_f64().unwrap_or(0.0)
    ))
}
