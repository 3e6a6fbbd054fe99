//! Parameters of the PLAHX planner: the paper's Table 5 plus the choices this implementation
//! adds (islands, budgets, guidance, ablation switches). Every field is a key of the TOML config
//! file (`plahx plan --config FILE`). Table 5's parameters default to the paper's values; the
//! additions default to what DESIGN.md measured best at scale. `paper = true` (`plahx plan
//! --paper`) starts from [`PlahxConfig::paper`] instead: every addition that changes what the
//! method does is off, and later keys still override.
//!
//! ```toml
//! population = 20          # N_pop
//! max_subspace = "half"    # l_max: "half" = ⌊|A|/2⌋, or a number
//! generations = 100        # M
//! stop_after = 0           # N_stop (the paper: 2); 0 = no N_stop stop (anytime)
//! mutation_base = 0.05     # p_mut = mutation_base + (M − m)/(mutation_divisor · M)
//! mutation_divisor = 10.0
//! rho0 = 0.1               # ρ = rho0 · e^(−rho_decay · m)
//! rho_decay = 0.025
//! tau = 200.0              # τ
//! weight_floor = 0.1       # ℓ_b
//! islands = 1              # this implementation's additions follow
//! migrate_every = 5
//! migrants = 1             # emigrants selected (the best) per migration
//! replace_rate = 1         # at most this many members replaced per arrival (fair replace)
//! topology = "ring"        # or "full", or { edges = [[0, 1], [1, 0]] }
//! migration = "p2p"        # or "broadcast"
//! seed = 0
//! threads = 1
//! fallback = true
//! conflicts = "search"     # or "off"
//! bound_sharing = "generation"   # or "immediate"
//! stop_at_optimum = true
//! polish_expansions = 100000
//! local_expansions = 10000
//! population_expansions = 200000
//! seeding = "guided"       # or "random" (the paper): genomes from s_I's relaxed plan and landmarks
//! guided_share = 0.5       # the share of guided genomes in every island
//! variation = "directed"   # or "paper": failed members grow, solved ones explore or recombine
//! local_search = "anytime" # or "astar" (the paper): GBFS first, then A* and bounded GBFS under f_global
//! effort = "scaled"        # or "fixed": budgets follow |A| and hFF(s_I)
//! stall_generations = 1    # stop after this many generations without a cheaper plan, 0 = off
//! rescue_after = 4         # no plan after this many generations: one genome from a greedy probe, 0 = off
//! keep_seeking = true      # members without a plan keep looking for a first one once another has one
//! fallback_search = "gbfs" # or "astar"
//! eliminate_redundant = true # drop redundant plan steps before archiving
//! paper = false            # true: start from the paper's configuration (see above)
//! ```

use super::error::PlahxError;
use super::migration::MigrationMode;
use super::topology::Topology;
use serde::{Deserialize, Serialize};

/// l_max: the largest genome length.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum SubspaceLimit {
    /// ⌊|A|/2⌋ (the paper's default), written `"half"`.
    Half(HalfMarker),
    Fixed(usize),
}

/// The string `"half"` in TOML/JSON.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HalfMarker {
    Half,
}

impl Default for SubspaceLimit {
    fn default() -> Self {
        SubspaceLimit::Half(HalfMarker::Half)
    }
}

impl SubspaceLimit {
    /// l_max for a task with `actions` ground actions.
    ///
    /// ```
    /// use plahx_core::plahx::SubspaceLimit;
    /// assert_eq!(SubspaceLimit::default().resolve(45), 22);
    /// assert_eq!(SubspaceLimit::Fixed(7).resolve(45), 7);
    /// ```
    pub fn resolve(self, actions: usize) -> usize {
        match self {
            SubspaceLimit::Half(_) => actions / 2,
            SubspaceLimit::Fixed(n) => n,
        }
    }
}

impl std::str::FromStr for SubspaceLimit {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        if s == "half" {
            return Ok(SubspaceLimit::default());
        }
        s.parse::<usize>()
            .map(SubspaceLimit::Fixed)
            .map_err(|_| format!("expected `half` or a number, found `{s}`"))
    }
}

/// Where the conflict recorder observes precondition conflicts (see DESIGN.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum ConflictMode {
    /// In each local search: when a state reached by action a_k is expanded, every subspace
    /// action whose precondition a_k deleted conflicts with a_k.
    #[default]
    Search,
    /// No conflict recording (ablation): all weights stay 1, sampling is uniform.
    Off,
}

/// When local searches see a plan found by another local search (see DESIGN.md).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum BoundSharing {
    /// Every local search of generation m is bounded by f_global as it stood when the
    /// generation began; plans found during the generation lower f_global for the next one.
    /// This is what the paper's concurrent searches see when they run at once, and it makes a
    /// run independent of the thread count.
    #[default]
    Generation,
    /// A plan lowers the bound of all concurrent and later local searches at once (fewer
    /// expansions; with several threads the result depends on timing).
    Immediate,
}

/// How the initial genomes are drawn (see `seeding.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Seeding {
    /// The paper: lengths uniform in [3, l_max], actions uniform without replacement.
    Random,
    /// A share (`guided_share`) of each island starts from the relaxed plan of s_I and from
    /// one action per LM-cut landmark of s_I; the rest as `random`.
    #[default]
    Guided,
}

/// How offspring are made (see `growth.rs`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Variation {
    /// The paper's union, compatibility-guided sampling and uniform-ω mutation for everyone.
    Paper,
    /// A member whose search failed grows by the actions the relaxed plan of its search's
    /// closest state needs; a member that found a plan keeps that plan's actions and
    /// recombines them with another plan-holder's (union, then the paper's sampling down to
    /// l_max and its mutation). Everyone else as `paper`.
    #[default]
    Directed,
}

/// The search inside a subspace.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LocalSearch {
    /// The paper: A* + hFF under f_global.
    Astar,
    /// Lazy GBFS + hFF with preferred operators while no plan exists (f_global = ∞). Once
    /// one does, the island's searches alternate by position: A* + hFF under f_global, and
    /// the same GBFS bounded by f_global (states with g + h ≥ f_global dropped).
    #[default]
    Anytime,
}

/// The search one local search runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum LocalAlgorithm {
    /// A* + hFF under f_global.
    #[default]
    Astar,
    /// Lazy GBFS + hFF with preferred operators, bounded by f_global when there is one.
    Gbfs,
}

impl LocalSearch {
    /// The search of an island's `position`-th search of a generation that starts at
    /// f_global = `bound`. A function of the job alone, so every process of a cluster runs
    /// the same search for it.
    ///
    /// A* under f_global improves plans by a step or two where hFF is informative (miconic,
    /// blocks); bounded GBFS finds the much shorter plans that A* cannot reach within its
    /// budget where hFF has wide plateaus (gripper's two-handed trips: prob10 69 → 65). An
    /// island improving with both gets both (DESIGN.md, "PLAHX at scale").
    ///
    /// ```
    /// use plahx_core::plahx::{LocalAlgorithm, LocalSearch};
    /// assert_eq!(LocalSearch::Anytime.algorithm(u32::MAX, 0), LocalAlgorithm::Gbfs);
    /// assert_eq!(LocalSearch::Anytime.algorithm(40, 0), LocalAlgorithm::Astar);
    /// assert_eq!(LocalSearch::Anytime.algorithm(40, 1), LocalAlgorithm::Gbfs);
    /// assert_eq!(LocalSearch::Astar.algorithm(u32::MAX, 1), LocalAlgorithm::Astar);
    /// ```
    pub fn algorithm(self, bound: u32, position: u32) -> LocalAlgorithm {
        match self {
            LocalSearch::Astar => LocalAlgorithm::Astar,
            LocalSearch::Anytime if bound == u32::MAX || position % 2 == 1 => LocalAlgorithm::Gbfs,
            LocalSearch::Anytime => LocalAlgorithm::Astar,
        }
    }
}

/// Where the expansion budgets come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Effort {
    /// `local_expansions` and `population_expansions` as given.
    Fixed,
    /// The local and polishing budgets follow the task (see `effort.rs`); the configured
    /// values are their caps.
    #[default]
    Scaled,
}

/// The full-space search of the fallback.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FallbackSearch {
    /// A* + hFF.
    Astar,
    /// Lazy GBFS + hFF with preferred operators (finds plans on much larger tasks).
    #[default]
    Gbfs,
}

/// The planner's configuration.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PlahxConfig {
    /// N_pop: individuals in the whole population (all islands together).
    pub population: usize,
    /// l_max: the largest genome length.
    pub max_subspace: SubspaceLimit,
    /// M: the maximum number of generations.
    pub generations: usize,
    /// N_stop: stop once the archive holds this many plans; 0 = never (the default, an
    /// anytime run that stops at a proven optimum, the stall stop or a budget; the paper: 2).
    pub stop_after: usize,
    /// p_mut = mutation_base + (M − m) / (mutation_divisor · M).
    pub mutation_base: f64,
    pub mutation_divisor: f64,
    /// ρ(m) = rho0 · e^(−rho_decay · m).
    pub rho0: f64,
    pub rho_decay: f64,
    /// τ: the decay rate of the penalty.
    pub tau: f64,
    /// ℓ_b: the lower bound of a compatibility weight.
    pub weight_floor: f64,
    /// Sub-populations; individuals are split evenly.
    pub islands: usize,
    /// Migrate every this many generations (ring topology).
    pub migrate_every: usize,
    /// Individuals each island sends per migration (its best).
    pub migrants: usize,
    /// At most this many of an arrival's migrants replace the receiver's worst members, each
    /// only if it is better (pagmo2's fair replacement with a rate).
    pub replace_rate: usize,
    /// Where migrants go.
    pub topology: Topology,
    /// One neighbour per migration in turn (p2p), or all of them (broadcast).
    pub migration: MigrationMode,
    /// Seed of every random choice.
    pub seed: u64,
    /// Worker threads for local searches.
    pub threads: usize,
    /// If M generations end with an empty archive, search the full action space.
    pub fallback: bool,
    pub conflicts: ConflictMode,
    pub bound_sharing: BoundSharing,
    /// Stop as soon as the best archived plan costs no more than an admissible lower bound
    /// (LM-cut of the initial state): no cheaper plan exists, so the returned plan cannot
    /// change.
    pub stop_at_optimum: bool,
    /// Expansion budget of the polishing search: when the population phase ends with a plan
    /// not proven optimal, one full-space A* bounded by that plan's cost looks for a cheaper
    /// one. 0 = no polishing (the pure method's plan is returned).
    pub polish_expansions: u64,
    /// Expansion budget of one local search (the paper leaves it open; subspace searches
    /// are meant to be small).
    pub local_expansions: u64,
    /// Expansion budget of all local searches together; when spent, the population phase
    /// ends as if M generations had passed (and the fallback runs). The paper bounds
    /// generations only, which on tasks larger than its own lets one generation cost more
    /// than a full search. 0 = unlimited.
    pub population_expansions: u64,
    /// How the initial genomes are drawn.
    pub seeding: Seeding,
    /// The share of each island's initial genomes that `seeding = "guided"` guides.
    pub guided_share: f64,
    /// How offspring are made.
    pub variation: Variation,
    /// The search inside a subspace.
    pub local_search: LocalSearch,
    /// Where the expansion budgets come from.
    pub effort: Effort,
    /// Once a plan exists, stop after this many generations in a row that found no cheaper
    /// one (0 = never: the paper's N_stop and M decide).
    pub stall_generations: usize,
    /// After this many generations in which no island found a plan, every island's last
    /// member takes the genome of a greedy probe's plan (`rescue.rs`); 0 = never.
    pub rescue_after: u32,
    /// Once a plan exists, members that have not found one yet keep searching as before it
    /// (lazy GBFS with preferred operators and the full local budget, without f_global)
    /// instead of switching to the improving searches; the members holding plans improve
    /// them.
    pub keep_seeking: bool,
    /// The search the fallback runs.
    pub fallback_search: FallbackSearch,
    /// Remove redundant steps from every plan before it enters the archive (greedy action
    /// elimination, `search/elimination.rs`), so f_global falls by the detours greedy
    /// searches take.
    pub eliminate_redundant: bool,
    /// Whether this configuration started from [`PlahxConfig::paper`] (the TOML key
    /// `paper = true` makes the other keys override the paper's configuration instead of the
    /// default one).
    pub paper: bool,
}

impl Default for PlahxConfig {
    fn default() -> Self {
        PlahxConfig {
            population: 20,
            max_subspace: SubspaceLimit::default(),
            generations: 100,
            stop_after: 0,
            mutation_base: 0.05,
            mutation_divisor: 10.0,
            rho0: 0.1,
            rho_decay: 0.025,
            tau: 200.0,
            weight_floor: 0.1,
            islands: 1,
            migrate_every: 5,
            migrants: 1,
            replace_rate: 1,
            topology: Topology::Ring,
            migration: MigrationMode::P2p,
            seed: 0,
            threads: 1,
            fallback: true,
            conflicts: ConflictMode::Search,
            bound_sharing: BoundSharing::Generation,
            stop_at_optimum: true,
            polish_expansions: 100_000,
            local_expansions: 10_000,
            population_expansions: 200_000,
            seeding: Seeding::Guided,
            guided_share: 0.5,
            variation: Variation::Directed,
            local_search: LocalSearch::Anytime,
            effort: Effort::Scaled,
            stall_generations: 1,
            rescue_after: 4,
            keep_seeking: true,
            fallback_search: FallbackSearch::Gbfs,
            eliminate_redundant: true,
            paper: false,
        }
    }
}

impl PlahxConfig {
    /// The pure method: Table 5's values, no fallback, no polishing, and none of the
    /// guidance this implementation adds (random seeding, the paper's variation, A* in every
    /// subspace, fixed budgets, no stall stop). What stays is what DESIGN.md lists as the
    /// reading of the paper's concurrency (lockstep bound, memo) and the effort caps that
    /// keep a hopeless run finite; `stop_at_optimum` never changes the returned plan.
    ///
    /// ```
    /// use plahx_core::plahx::{PlahxConfig, Seeding};
    /// let p = PlahxConfig::paper();
    /// assert!(p.paper && !p.fallback && p.polish_expansions == 0);
    /// assert_eq!((p.population, p.stop_after, p.seeding), (20, 2, Seeding::Random));
    /// ```
    pub fn paper() -> PlahxConfig {
        PlahxConfig {
            fallback: false,
            polish_expansions: 0,
            seeding: Seeding::Random,
            variation: Variation::Paper,
            local_search: LocalSearch::Astar,
            effort: Effort::Fixed,
            stall_generations: 0,
            rescue_after: 0,
            keep_seeking: false,
            stop_after: 2,
            fallback_search: FallbackSearch::Astar,
            eliminate_redundant: false,
            paper: true,
            ..PlahxConfig::default()
        }
    }

    /// p_mut at generation m (1-based).
    ///
    /// ```
    /// let c = plahx_core::plahx::PlahxConfig::default();
    /// assert!((c.mutation_probability(100) - 0.05).abs() < 1e-12);
    /// assert!((c.mutation_probability(0) - 0.15).abs() < 1e-12);
    /// ```
    pub fn mutation_probability(&self, m: usize) -> f64 {
        let big_m = self.generations.max(1) as f64;
        let m = (m as f64).min(big_m);
        (self.mutation_base + (big_m - m) / (self.mutation_divisor * big_m)).clamp(0.0, 1.0)
    }

    /// ρ at generation m.
    pub fn rho(&self, m: usize) -> f64 {
        self.rho0 * (-self.rho_decay * m as f64).exp()
    }

    /// Reads a TOML config file's text; unknown keys are errors.
    ///
    /// ```
    /// use plahx_core::plahx::{PlahxConfig, SubspaceLimit};
    /// let c = PlahxConfig::from_toml("population = 6\nmax_subspace = 11\n").unwrap();
    /// assert_eq!((c.population, c.max_subspace), (6, SubspaceLimit::Fixed(11)));
    /// assert!(PlahxConfig::from_toml("populaton = 6").unwrap_err().to_string().contains("populaton"));
    /// ```
    pub fn from_toml(text: &str) -> Result<PlahxConfig, PlahxError> {
        Self::from_toml_over(text, None)
    }

    /// As [`from_toml`](Self::from_toml), but keys the text does not set come from `base`
    /// (or, when `base` is `None`, from the paper's configuration if the text says
    /// `paper = true`, else from the default). `plahx plan --paper --config FILE` uses this.
    ///
    /// ```
    /// use plahx_core::plahx::{PlahxConfig, Seeding};
    /// let c = PlahxConfig::from_toml("paper = true\npopulation = 6\n").unwrap();
    /// assert_eq!((c.population, c.seeding, c.fallback), (6, Seeding::Random, false));
    /// let d = PlahxConfig::from_toml_over("fallback = true", Some(PlahxConfig::paper())).unwrap();
    /// assert!(d.fallback && d.paper && d.seeding == Seeding::Random);
    /// ```
    pub fn from_toml_over(
        text: &str,
        base: Option<PlahxConfig>,
    ) -> Result<PlahxConfig, PlahxError> {
        let syntax = |e: toml::de::Error| PlahxError::ConfigSyntax(e.to_string());
        // The first read reports errors with their line and column.
        let plain: PlahxConfig = toml::from_str(text).map_err(syntax)?;
        let base = match base {
            Some(b) => Some(b),
            None if plain.paper => Some(PlahxConfig::paper()),
            None => None,
        };
        let c = match base {
            None => plain,
            Some(base) => {
                let keys: toml::Table = toml::from_str(text).map_err(syntax)?;
                let toml::Value::Table(mut merged) = toml::Value::try_from(&base)
                    .map_err(|e| PlahxError::ConfigSyntax(e.to_string()))?
                else {
                    unreachable!("a struct serialises as a table")
                };
                merged.extend(keys);
                toml::Value::Table(merged).try_into().map_err(syntax)?
            }
        };
        c.check()?;
        Ok(c)
    }

    /// Rejects values the method cannot run with, naming the field.
    pub fn check(&self) -> Result<(), PlahxError> {
        let bad = |field: &'static str, why: &str| Err(PlahxError::config(field, why));
        if self.population == 0 {
            return bad("population", "must be at least 1");
        }
        if self.islands == 0 || self.islands > self.population {
            return bad("islands", "must be between 1 and the population size");
        }
        if self.threads == 0 {
            return bad("threads", "must be at least 1");
        }
        if self.migrate_every == 0 {
            return bad("migrate_every", "must be at least 1");
        }
        if self.tau.is_nan() || self.tau <= 0.0 {
            return bad("tau", "must be positive");
        }
        if !(0.0..=1.0).contains(&self.weight_floor) {
            return bad("weight_floor", "must be within [0, 1]");
        }
        if self.mutation_divisor.is_nan() || self.mutation_divisor <= 0.0 {
            return bad("mutation_divisor", "must be positive");
        }
        if self.rho0.is_nan() || self.rho0 < 0.0 {
            return bad("rho0", "must not be negative");
        }
        if !(0.0..=1.0).contains(&self.guided_share) {
            return bad("guided_share", "must be within [0, 1]");
        }
        if let SubspaceLimit::Fixed(n) = self.max_subspace {
            if n < 1 {
                return bad("max_subspace", "must be at least 1");
            }
        }
        self.topology.check(self.islands as u32)
    }
}
