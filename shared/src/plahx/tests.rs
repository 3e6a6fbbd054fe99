//! Tests of the population search: the invariants the paper states and the ones this
//! implementation promises (bounds, determinism, validity, completeness with fallback).

use super::*;
use crate::ground::{ground, GroundTask};
use crate::heuristic::HeuristicKind;
use crate::pddl::{parse_task, SourceFile};
use crate::planner::{solve, Algorithm};
use crate::search::SearchOptions;
use crate::validate::validate_names;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

const BLOCKS: &str = "(define (domain bw) (:requirements :strips)
  (:predicates (on ?x ?y) (ontable ?x) (clear ?x) (handempty) (holding ?x))
  (:action pick-up :parameters (?x) :precondition (and (clear ?x) (ontable ?x) (handempty))
    :effect (and (not (ontable ?x)) (not (clear ?x)) (not (handempty)) (holding ?x)))
  (:action put-down :parameters (?x) :precondition (holding ?x)
    :effect (and (not (holding ?x)) (clear ?x) (handempty) (ontable ?x)))
  (:action stack :parameters (?x ?y) :precondition (and (holding ?x) (clear ?y))
    :effect (and (not (holding ?x)) (not (clear ?y)) (clear ?x) (handempty) (on ?x ?y)))
  (:action unstack :parameters (?x ?y) :precondition (and (on ?x ?y) (clear ?x) (handempty))
    :effect (and (holding ?x) (clear ?y) (not (clear ?x)) (not (handempty)) (not (on ?x ?y)))))";

fn blocks_problem(n: usize) -> String {
    // A tower 1..n (1 on the table) to be reversed.
    let objs: Vec<String> = (1..=n).map(|i| format!("b{i}")).collect();
    let mut init = vec![
        "(handempty)".to_string(),
        "(ontable b1)".into(),
        format!("(clear b{n})"),
    ];
    for i in 2..=n {
        init.push(format!("(on b{i} b{})", i - 1));
    }
    let goal: Vec<String> = (1..n).map(|i| format!("(on b{i} b{})", i + 1)).collect();
    format!(
        "(define (problem tower) (:domain bw) (:objects {}) (:init {}) (:goal (and {})))",
        objs.join(" "),
        init.join(" "),
        goal.join(" ")
    )
}

fn task(domain: &str, problem: &str) -> (crate::pddl::LiftedTask, GroundTask) {
    let (lifted, _) = parse_task(
        &SourceFile::new("d.pddl", domain),
        &SourceFile::new("p.pddl", problem),
    )
    .unwrap();
    let g = ground(&lifted);
    (lifted, g)
}

fn names(g: &GroundTask, plan: &[u32]) -> Vec<String> {
    plan.iter()
        .map(|&a| g.actions[a as usize].name.clone())
        .collect()
}

#[test]
fn critical_actions_are_in_every_subspace() {
    let (_, g) = task(BLOCKS, &blocks_problem(4));
    let space = ActionSpace::new(&g, g.actions.len() / 2);
    assert!(!space.critical.is_empty());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    let weights = ConflictRecorder::new(g.actions.len(), 200.0, 0.1);
    let mut scratch = Vec::new();
    let mut genome = space.random_genome(&mut rng);
    for _ in 0..200 {
        let partner = space.random_genome(&mut rng);
        genome = space.offspring(&genome, &partner, &weights, 0.5, &mut rng, &mut scratch);
        assert!(
            genome.iter().all(|&a| !space.is_critical(a)),
            "genomes never hold critical actions"
        );
        let sub = space.subspace(&genome);
        assert!(space.critical.iter().all(|c| sub.binary_search(c).is_ok()));
        assert!(genome.iter().all(|a| sub.binary_search(a).is_ok()));
    }
    // Critical means: adds a goal fact or is applicable initially.
    for &c in &space.critical {
        let a = &g.actions[c as usize];
        let adds_goal = a.add.iter().any(|f| g.goal.contains(f));
        let applicable = a.pre.iter().all(|f| g.init.contains(f));
        assert!(adds_goal || applicable, "{} is not critical", a.name);
    }
}

#[test]
fn genome_lengths_stay_within_bounds_after_sampling_and_mutation() {
    let (_, g) = task(BLOCKS, &blocks_problem(5));
    for l_max in [3, 5, 7, g.actions.len() / 2] {
        let space = ActionSpace::new(&g, l_max);
        let mut rng = ChaCha8Rng::seed_from_u64(l_max as u64);
        let mut weights = ConflictRecorder::new(g.actions.len(), 200.0, 0.1);
        // Make some pairs incompatible so that sampling is not uniform.
        for a in 0..10u32 {
            weights.penalize(ConflictEvent::new(a, a + 1).unwrap(), 0.5);
        }
        let mut pop: Vec<Vec<u32>> = (0..8).map(|_| space.random_genome(&mut rng)).collect();
        let mut scratch = Vec::new();
        for _ in 0..100 {
            for i in 0..pop.len() {
                let j = (i + 1) % pop.len();
                let child =
                    space.offspring(&pop[i], &pop[j], &weights, 1.0, &mut rng, &mut scratch);
                assert!(
                    child.len() >= space.min_len && child.len() <= space.max_len,
                    "l = {} outside [{}, {}]",
                    child.len(),
                    space.min_len,
                    space.max_len
                );
                let mut d = child.clone();
                d.sort_unstable();
                d.dedup();
                assert_eq!(d.len(), child.len(), "genomes hold distinct actions");
                pop[i] = child;
            }
        }
        assert_eq!(space.min_len, 3);
        assert_eq!(space.max_len, l_max.min(space.pool.len()));
    }
}

#[test]
fn sampling_prefers_compatible_actions() {
    // C = {0..9}; action 0 conflicts with everyone: ω(0) is far below the rest.
    let mut w = ConflictRecorder::new(10, 200.0, 0.1);
    for b in 1..10 {
        for _ in 0..9 {
            w.penalize(ConflictEvent::new(0, b).unwrap(), 0.1);
        }
    }
    let items: Vec<u32> = (0..10).collect();
    let omega: Vec<f64> = items.iter().map(|&a| w.omega(a, |_| true, 10)).collect();
    assert!((omega[0] - 9.0 * 0.1).abs() < 1e-9, "ω(0) = {}", omega[0]);
    assert!((omega[1] - (8.0 + 0.1)).abs() < 1e-9, "ω(1) = {}", omega[1]);
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    let picked_zero = (0..2000)
        .filter(|_| weighted_sample(&items, &omega, 1, &mut rng)[0] == 0)
        .count();
    // p(0) = 0.9 / (0.9 + 9 · 8.1) ≈ 1.2 %; uniform would be 10 %.
    assert!(
        picked_zero < 60,
        "action 0 drawn {picked_zero} times in 2000"
    );
}

#[test]
fn penalty_formula_on_known_inputs() {
    let mut r = ConflictRecorder::new(3, 200.0, 0.1);
    let e = ConflictEvent::new(0, 2).unwrap();
    let rho = 0.1 * (-0.025f64 * 4.0).exp(); // ρ at generation 4
    r.penalize(e, rho);
    assert!((r.weight(0, 2) - (1.0 - rho)).abs() < 1e-12);
    r.penalize(e, rho);
    assert!((r.weight(2, 0) - (1.0 - rho - rho * 200.0 / 199.0)).abs() < 1e-12);
    assert_eq!(r.count(0, 2), 2);
    assert_eq!(r.weight(0, 1), 1.0, "untouched pairs keep w = 1");
    // Past ε = τ the formula would reward conflicts; the weight is pinned at ℓ_b instead.
    let mut tiny = ConflictRecorder::new(2, 2.0, 0.25);
    let e = ConflictEvent::new(0, 1).unwrap();
    for _ in 0..5 {
        tiny.penalize(e, 0.01);
    }
    assert_eq!(tiny.weight(0, 1), 0.25);
    let c = PlahxConfig::default();
    assert!((c.rho(4) - rho).abs() < 1e-15);
    assert!((c.mutation_probability(50) - (0.05 + 50.0 / 1000.0)).abs() < 1e-12);
}

#[test]
fn tiny_instance_optimal_plan_survives_bound_pruning() {
    for n in 2..=4 {
        let (lifted, g) = task(BLOCKS, &blocks_problem(n));
        let optimal = solve(
            &lifted,
            Algorithm::Astar,
            HeuristicKind::Max,
            &SearchOptions::default(),
        );
        for sharing in [BoundSharing::Generation, BoundSharing::Immediate] {
            let config = PlahxConfig {
                bound_sharing: sharing,
                ..PlahxConfig::default()
            };
            let r = run(&g, &config, &RunLimits::default()).unwrap();
            assert_eq!(
                r.cost,
                Some(optimal.length as u32),
                "tower of {n}, {sharing:?}: {:?}",
                r.source
            );
            // f_global only ever decreases, and ends at the returned plan's cost.
            assert!(r.f_global.windows(2).all(|w| w[1].value < w[0].value));
            assert_eq!(r.f_global.last().map(|p| p.value), r.cost);
        }
    }
}

#[test]
fn every_returned_plan_passes_the_lifted_validator() {
    let post = crate::test_fixtures::logistics_problem("(lies x d) (lies y a)");
    let cases = [
        (BLOCKS.to_string(), blocks_problem(3)),
        (BLOCKS.to_string(), blocks_problem(5)),
        (crate::test_fixtures::LOGISTICS.to_string(), post),
    ];
    for (d, p) in &cases {
        let (lifted, g) = task(d, p);
        for seed in 0..4 {
            for fallback in [true, false] {
                let config = PlahxConfig {
                    seed,
                    fallback,
                    islands: 1 + seed as usize % 2,
                    ..PlahxConfig::default()
                };
                let r = run(&g, &config, &RunLimits::default()).unwrap();
                for a in &r.archive {
                    let v = validate_names(&lifted, &names(&g, &a.plan)).unwrap();
                    assert!(v.is_valid(), "archived plan invalid: {v}");
                    assert_eq!(a.cost as usize, a.plan.len());
                }
                if fallback {
                    assert!(
                        r.plan.is_some(),
                        "with the fallback every solvable task is solved"
                    );
                }
                if let Some(plan) = &r.plan {
                    assert_eq!(Some(plan.len() as u32), r.cost);
                    assert_eq!(r.fallback_used, r.source == Some(PlanSource::Fallback));
                }
            }
        }
    }
}

#[test]
fn same_seed_same_run() {
    let (_, g) = task(BLOCKS, &blocks_problem(5));
    let strip = |mut r: PlahxReport| {
        r.cpu_seconds = 0.0;
        r.seconds = 0.0;
        r.f_global.iter_mut().for_each(|p| p.seconds = 0.0);
        r.archive.iter_mut().for_each(|a| a.seconds = 0.0);
        serde_json::to_string(&r).unwrap()
    };
    for islands in [1, 2] {
        let config = PlahxConfig {
            seed: 42,
            islands,
            generations: 30,
            stop_after: 3,
            ..PlahxConfig::default()
        };
        let a = strip(run(&g, &config, &RunLimits::default()).unwrap());
        let b = strip(run(&g, &config, &RunLimits::default()).unwrap());
        assert_eq!(a, b, "two runs with one seed differ");
        // With per-generation bounds the thread count does not change the run.
        let threaded = PlahxConfig {
            threads: 2,
            ..config.clone()
        };
        assert_eq!(a, strip(run(&g, &threaded, &RunLimits::default()).unwrap()));
        let other = PlahxConfig { seed: 43, ..config };
        let _ = run(&g, &other, &RunLimits::default()).unwrap();
    }
}

#[test]
fn the_pure_method_can_fail_and_the_fallback_completes_it() {
    // A corridor where the only plan needs every action: random subspaces almost never hold
    // it, so with one generation the population finds nothing.
    let g = corridor();
    // The paper's random seeding (the default's guided genomes hold the relaxed plan, which
    // here is the plan).
    let pure = PlahxConfig {
        generations: 1,
        ..PlahxConfig::paper()
    };
    let r = run(&g, &pure, &RunLimits::default()).unwrap();
    assert!(r.plan.is_none() && !r.fallback_used);
    let with = PlahxConfig {
        generations: 1,
        fallback: true,
        ..PlahxConfig::paper()
    };
    let r = run(&g, &with, &RunLimits::default()).unwrap();
    assert_eq!(r.source, Some(PlanSource::Fallback));
    assert_eq!(r.cost, Some(13));
    // The default seeds genomes from the relaxed plan of s_I, which holds this plan: the
    // population finds it in the first generation.
    let guided = PlahxConfig {
        generations: 1,
        ..PlahxConfig::default()
    };
    let r = run(&g, &guided, &RunLimits::default()).unwrap();
    assert!(
        matches!(r.source, Some(PlanSource::Population { .. })),
        "{:?}",
        r.source
    );
    assert_eq!(r.cost, Some(13));
}

#[test]
fn conflicts_switch_changes_the_weights() {
    let (_, g) = task(BLOCKS, &blocks_problem(4));
    let on = run(
        &g,
        &PlahxConfig {
            generations: 5,
            stop_after: 100,
            ..PlahxConfig::default()
        },
        &RunLimits::default(),
    )
    .unwrap();
    let off = run(
        &g,
        &PlahxConfig {
            generations: 5,
            stop_after: 100,
            conflicts: ConflictMode::Off,
            ..PlahxConfig::default()
        },
        &RunLimits::default(),
    )
    .unwrap();
    assert!(
        on.conflicted_pairs > 0,
        "blocks genomes conflict (pick-up deletes handempty)"
    );
    assert_eq!(off.conflicted_pairs, 0);
}

#[test]
fn islands_exchange_migrants_and_conflicts() {
    let (_, g) = task(BLOCKS, &blocks_problem(4));
    // Random seeding: guided genomes are the same on every island by design.
    let config = PlahxConfig {
        islands: 2,
        population: 4,
        migrate_every: 1,
        seeding: Seeding::Random,
        ..PlahxConfig::default()
    };
    let ctx = IslandContext::new(&g, &config);
    let mut a = Island::new(0, 2, &ctx);
    let b = Island::new(1, 2, &ctx);
    assert_ne!(
        a.members[0].genome, b.members[0].genome,
        "islands draw from different streams"
    );
    let step = GenerationStep {
        generation: 1,
        bound: u32::MAX,
        time_left: None,
    };
    let report = a.evolve(&ctx, &step, Vec::new());
    let emigrants = report
        .outputs
        .iter()
        .find_map(|o| match o {
            OutputSignal::Migrants { migrants, .. } => Some(migrants.clone()),
            _ => None,
        })
        .expect("migrate_every = 1 sends every generation");
    assert_eq!(emigrants.len(), config.migrants);
    let mut router = Router::new(Topology::Ring, MigrationMode::P2p, 2);
    for o in report.outputs {
        match o {
            OutputSignal::Migrants {
                generation,
                migrants,
            } => router.migrants(0, generation, migrants),
            OutputSignal::ConflictDeltas { generation, events } => {
                router.conflict_deltas(0, generation, events)
            }
            OutputSignal::PlanFound { .. } => {}
        }
    }
    let mut mail = router.take_mail();
    assert!(!mail.contains_key(&0), "nothing goes back to the sender");
    let inbox = mail.remove(&1).unwrap();
    assert!(inbox
        .iter()
        .any(|s| matches!(s, InputSignal::Migrants { from: 0, .. })));
    assert_eq!(router.log().len(), emigrants.len());
    assert_eq!(router.log()[0].destination, 1);
    assert_eq!(
        router.log()[0].genome_hash,
        genome_hash(&emigrants[0].genome)
    );
    // Island 1 has not searched: its members' fitness is unknown, so a searched migrant is
    // better and replaces one of them.
    let mut b2 = b.clone();
    let before = b2.recorder.conflicted_pairs();
    let deltas = inbox
        .iter()
        .any(|s| matches!(s, InputSignal::ConflictDeltas { .. }));
    b2.evolve(
        &ctx,
        &GenerationStep {
            generation: 2,
            ..step
        },
        inbox,
    );
    if deltas {
        assert!(b2.recorder.conflicted_pairs() > before);
    }
}

/// Islands spread over several archipelagos, as over several workers: each holds some of
/// the islands; together they run the same generation.
struct Spread<'c, 't> {
    parts: Vec<LocalArchipelago<'c, 't>>,
    /// After this generation every island is snapshotted and restored into fresh
    /// archipelagos regrouped differently (a worker lost and its islands moved).
    move_after: Option<u32>,
    ctx: &'c IslandContext<'t>,
}

impl Archipelago for Spread<'_, '_> {
    fn island_ids(&self) -> Vec<IslandId> {
        let mut ids: Vec<IslandId> = self.parts.iter().flat_map(|p| p.island_ids()).collect();
        ids.sort_unstable();
        ids
    }

    fn evolve(
        &mut self,
        step: &GenerationStep,
        mut mail: Mailbox,
    ) -> Result<Vec<IslandReport>, PlahxError> {
        let mut reports = Vec::new();
        for part in &mut self.parts {
            let mine: Mailbox = part
                .island_ids()
                .into_iter()
                .filter_map(|id| mail.remove(&id).map(|m| (id, m)))
                .collect();
            reports.extend(part.evolve(step, mine)?);
        }
        if self.move_after == Some(step.generation) {
            let snapshots: Vec<Vec<u8>> = std::mem::take(&mut self.parts)
                .into_iter()
                .flat_map(|p| p.into_islands())
                .map(|i| i.snapshot())
                .collect();
            let restored: Vec<Island> = snapshots
                .iter()
                .map(|b| Island::restore(b, self.ctx).unwrap())
                .collect();
            let (odd, even): (Vec<Island>, Vec<Island>) =
                restored.into_iter().partition(|i| i.id % 2 == 1);
            self.parts = vec![
                LocalArchipelago::with_islands(self.ctx, odd).unwrap(),
                LocalArchipelago::with_islands(self.ctx, even).unwrap(),
            ];
        }
        reports.sort_by_key(|r| r.island);
        Ok(reports)
    }
}

fn untimed(mut r: PlahxReport) -> String {
    r.cpu_seconds = 0.0;
    r.seconds = 0.0;
    r.f_global.iter_mut().for_each(|p| p.seconds = 0.0);
    r.archive.iter_mut().for_each(|a| a.seconds = 0.0);
    serde_json::to_string(&r).unwrap()
}

#[test]
fn where_islands_live_does_not_change_the_run() {
    let (_, g) = task(BLOCKS, &blocks_problem(5));
    let config = PlahxConfig {
        seed: 7,
        islands: 4,
        population: 12,
        generations: 12,
        stop_after: 50,
        migrate_every: 2,
        polish_expansions: 0,
        ..PlahxConfig::default()
    };
    let whole = untimed(run(&g, &config, &RunLimits::default()).unwrap());
    let ctx = IslandContext::new(&g, &config);
    for move_after in [None, Some(5)] {
        let all = LocalArchipelago::new(&ctx).unwrap().into_islands();
        let (low, high): (Vec<Island>, Vec<Island>) = all.into_iter().partition(|i| i.id < 1);
        let mut spread = Spread {
            parts: vec![
                LocalArchipelago::with_islands(&ctx, high).unwrap(),
                LocalArchipelago::with_islands(&ctx, low).unwrap(),
            ],
            move_after,
            ctx: &ctx,
        };
        let r = Driver::new(&g, &config, &RunLimits::default())
            .run(&mut spread)
            .unwrap();
        assert!(!r.migrations.is_empty(), "the run migrates");
        assert_eq!(untimed(r), whole, "moved after {move_after:?}");
    }
}

/// An archipelago that reports a plan no island could have found.
struct Liar;

impl Archipelago for Liar {
    fn island_ids(&self) -> Vec<IslandId> {
        vec![0]
    }
    fn evolve(
        &mut self,
        step: &GenerationStep,
        _mail: Mailbox,
    ) -> Result<Vec<IslandReport>, PlahxError> {
        Ok(vec![IslandReport {
            island: 0,
            generation: step.generation,
            outputs: vec![
                OutputSignal::PlanFound {
                    individual: 0,
                    generation: step.generation,
                    cost: 1,
                    plan: vec![0],
                },
                OutputSignal::PlanFound {
                    individual: 1,
                    generation: step.generation,
                    cost: 1,
                    plan: vec![u32::MAX],
                },
            ],
            stats: GenerationStats::default(),
        }])
    }
}

#[test]
fn the_driver_archives_no_plan_it_cannot_validate() {
    let (_, g) = task(BLOCKS, &blocks_problem(4));
    let config = PlahxConfig {
        generations: 3,
        fallback: false,
        polish_expansions: 0,
        ..PlahxConfig::default()
    };
    let r = Driver::new(&g, &config, &RunLimits::default())
        .run(&mut Liar)
        .unwrap();
    assert!(r.archive.is_empty() && r.plan.is_none());
    assert_eq!(r.rejected_plans, 6, "two lies in each of 3 generations");
}

#[test]
fn an_archipelago_must_report_every_island() {
    struct Silent;
    impl Archipelago for Silent {
        fn island_ids(&self) -> Vec<IslandId> {
            vec![0, 1]
        }
        fn evolve(
            &mut self,
            _: &GenerationStep,
            _: Mailbox,
        ) -> Result<Vec<IslandReport>, PlahxError> {
            Ok(Vec::new())
        }
    }
    let (_, g) = task(BLOCKS, &blocks_problem(3));
    let config = PlahxConfig::default();
    let err = Driver::new(&g, &config, &RunLimits::default())
        .run(&mut Silent)
        .unwrap_err();
    assert!(matches!(err, PlahxError::Island { island: 0, .. }), "{err}");
}

#[test]
fn snapshots_reject_foreign_tasks() {
    let (_, big) = task(BLOCKS, &blocks_problem(5));
    let (_, small) = task(BLOCKS, &blocks_problem(3));
    let config = PlahxConfig::default();
    let big_ctx = IslandContext::new(&big, &config);
    let small_ctx = IslandContext::new(&small, &config);
    let island = Island::new(0, 20, &big_ctx);
    let bytes = island.snapshot();
    assert!(Island::restore(&bytes, &small_ctx).is_err());
    assert!(matches!(
        Island::restore(&bytes[..bytes.len() / 2], &big_ctx),
        Err(PlahxError::Snapshot(_))
    ));
}

#[test]
fn topology_and_migration_policy() {
    let migrant = |g: u32| Migrant {
        genome: vec![g],
        fitness: Fitness::UNKNOWN,
    };
    let mut broadcast = Router::new(Topology::Full, MigrationMode::Broadcast, 4);
    broadcast.migrants(2, 5, vec![migrant(1), migrant(2)]);
    let mail = broadcast.take_mail();
    assert_eq!(mail.keys().copied().collect::<Vec<_>>(), vec![0, 1, 3]);
    assert_eq!(broadcast.log().len(), 6, "two migrants to three islands");
    let edges = Topology::Edges(vec![(0, 3), (3, 0)]);
    assert!(edges.check(4).is_ok());
    assert!(Topology::Edges(vec![(0, 4)]).check(4).is_err());
    assert!(Topology::Edges(vec![(1, 1)]).check(4).is_err());
    let config = PlahxConfig::from_toml(
        "islands = 2\npopulation = 4\ntopology = { edges = [[0, 1]] }\nmigration = \"broadcast\"",
    )
    .unwrap();
    assert_eq!(config.topology, Topology::Edges(vec![(0, 1)]));
    assert_eq!(config.migration, MigrationMode::Broadcast);
    assert!(
        PlahxConfig::from_toml("islands = 2\npopulation = 4\ntopology = { edges = [[0, 2]] }")
            .is_err()
    );
}

#[test]
fn config_file_round_trip_and_errors() {
    let c = PlahxConfig {
        population: 6,
        max_subspace: SubspaceLimit::Fixed(11),
        islands: 3,
        conflicts: ConflictMode::Off,
        ..PlahxConfig::default()
    };
    let text = toml::to_string(&c).unwrap();
    assert_eq!(PlahxConfig::from_toml(&text).unwrap(), c);
    assert_eq!(
        PlahxConfig::from_toml("max_subspace = \"half\"")
            .unwrap()
            .max_subspace,
        SubspaceLimit::default()
    );
    let err = PlahxConfig::from_toml("islands = 30").unwrap_err();
    assert!(err.to_string().contains("islands"), "{err}");
    let err = PlahxConfig::from_toml("tau = -1.0").unwrap_err();
    assert!(err.to_string().contains("tau"), "{err}");
    let err = PlahxConfig::from_toml("population = \"many\"").unwrap_err();
    assert!(err.to_string().contains("population"), "{err}");
}

#[test]
fn search_conflicts_blame_the_deleting_action() {
    let (_, g) = task(BLOCKS, &blocks_problem(3));
    let find = |n: &str| {
        g.action_by_name(n)
            .unwrap_or_else(|| panic!("{n} not grounded"))
    };
    let (unstack32, putdown3, unstack21) = (
        find("(unstack b3 b2)"),
        find("(put-down b3)"),
        find("(unstack b2 b1)"),
    );
    let subspace = {
        let mut s = vec![unstack32, putdown3, unstack21];
        s.sort_unstable();
        s
    };
    // unstack b3 b2 deletes handempty, which unstack b2 b1 needs; put-down deletes only
    // (holding b3), which nobody else in the subspace needs... except itself.
    let events = search_conflicts(&g, &subspace, &[unstack32, putdown3]);
    assert!(
        events.contains(&ConflictEvent::new(unstack21, unstack32).unwrap()),
        "{events:?}"
    );
    assert!(!events
        .iter()
        .any(|e| e.first == putdown3.min(unstack21) && e.second == putdown3.max(unstack21)));
    // Only expanded actions are blamed.
    assert!(search_conflicts(&g, &subspace, &[]).is_empty());
}

#[test]
fn polishing_never_returns_a_longer_plan() {
    // Hanoi with 4 discs: concurrent local searches in narrow subspaces archive long plans.
    let (lifted, g) = hanoi(4);
    let optimal = solve(
        &lifted,
        Algorithm::Astar,
        HeuristicKind::Lmcut,
        &SearchOptions::default(),
    )
    .length as u32;
    assert_eq!(optimal, 15);
    let mut improved = 0;
    for seed in 0..6 {
        let pure = run(
            &g,
            &PlahxConfig {
                seed,
                polish_expansions: 0,
                ..PlahxConfig::default()
            },
            &RunLimits::default(),
        )
        .unwrap();
        let polished = run(
            &g,
            &PlahxConfig {
                seed,
                ..PlahxConfig::default()
            },
            &RunLimits::default(),
        )
        .unwrap();
        let (a, b) = (pure.cost.unwrap(), polished.cost.unwrap());
        assert!(
            b <= a && b >= optimal,
            "seed {seed}: pure {a}, polished {b}"
        );
        assert_eq!(pure.polish_expansions, 0);
        if b < a {
            improved += 1;
            assert_eq!(polished.source, Some(PlanSource::Polish));
        }
    }
    // Not an assertion on how often the population falls short, only that it can be seen.
    eprintln!("polishing improved {improved} of 6 runs");
}

/// Towers of Hanoi with `n` discs (d1 the smallest) stacked on p1, to be moved to p3; the
/// optimum is 2^n − 1 moves.
fn hanoi(n: usize) -> (crate::pddl::LiftedTask, GroundTask) {
    let d = "(define (domain hanoi) (:predicates (clear ?x) (on ?x ?y) (smaller ?x ?y))
      (:action move :parameters (?disc ?from ?to)
        :precondition (and (smaller ?to ?disc) (on ?disc ?from) (clear ?disc) (clear ?to))
        :effect (and (clear ?from) (on ?disc ?to) (not (on ?disc ?from)) (not (clear ?to)))))";
    let pegs = ["p1", "p2", "p3"];
    let discs: Vec<String> = (1..=n).map(|i| format!("d{i}")).collect();
    let mut init: Vec<String> = vec![
        "(clear p2)".into(),
        "(clear p3)".into(),
        "(clear d1)".into(),
    ];
    let below = |i: usize, peg: &str| discs.get(i + 1).cloned().unwrap_or(peg.to_string());
    for (i, a) in discs.iter().enumerate() {
        for p in pegs {
            init.push(format!("(smaller {p} {a})"));
        }
        for b in &discs[i + 1..] {
            init.push(format!("(smaller {b} {a})"));
        }
        init.push(format!("(on {a} {})", below(i, "p1")));
    }
    let goal: Vec<String> = (0..n)
        .map(|i| format!("(on {} {})", discs[i], below(i, "p3")))
        .collect();
    let p = format!(
        "(define (problem h{n}) (:domain hanoi) (:objects p1 p2 p3 {}) (:init {}) (:goal (and {})))",
        discs.join(" "),
        init.join(" "),
        goal.join(" ")
    );
    task(d, &p)
}

#[test]
fn islands_whose_searches_exhaust_their_subspaces_widen() {
    // Hanoi with 8 discs: a subspace holds a plan only if it holds nearly every action of
    // one, so no genome of l_max = |A|/2 does, and the searches exhaust their subspaces long
    // before their budget (DESIGN.md, "PLAHX at scale").
    let (lifted, g) = hanoi(8);
    let base = PlahxConfig {
        seed: 1,
        fallback: false,
        polish_expansions: 0,
        ..PlahxConfig::default()
    };
    let wide = run(&g, &base, &RunLimits::default()).unwrap();
    assert!(wide.widening >= 1, "{}", wide.widening);
    assert!(
        wide.genome_length_max > wide.max_genome_length,
        "genomes {} ≤ l_max {}",
        wide.genome_length_max,
        wide.max_genome_length
    );
    assert!(
        matches!(wide.source, Some(PlanSource::Population { .. })),
        "{:?}",
        wide.source
    );
    let plan = wide.plan.as_ref().unwrap();
    let v = validate_names(&lifted, &names(&g, plan)).unwrap();
    assert!(v.is_valid(), "{v}");
    // Fixed budgets (and the paper) keep l_max and the local budget as configured.
    let fixed = PlahxConfig {
        effort: Effort::Fixed,
        generations: 10,
        ..base
    };
    let narrow = run(&g, &fixed, &RunLimits::default()).unwrap();
    assert_eq!(narrow.widening, 0);
    assert!(narrow.genome_length_max <= narrow.max_genome_length);
}

/// A corridor of 14 cells whose only plan walks it end to end (13 steps, every forward
/// action); LM-cut's bound is that cost.
fn corridor() -> GroundTask {
    let d = "(define (domain line) (:predicates (at ?x) (next ?x ?y))
      (:action go :parameters (?x ?y) :precondition (and (at ?x) (next ?x ?y))
        :effect (and (at ?y) (not (at ?x)))))";
    let cells: Vec<String> = (0..14).map(|i| format!("c{i}")).collect();
    let mut init = vec!["(at c0)".to_string()];
    for i in 0..13 {
        init.push(format!("(next c{i} c{})", i + 1));
        init.push(format!("(next c{} c{i})", i + 1));
    }
    let p = format!(
        "(define (problem p) (:domain line) (:objects {}) (:init {}) (:goal (at c13)))",
        cells.join(" "),
        init.join(" ")
    );
    task(d, &p).1
}

#[test]
fn a_proven_optimum_ends_the_generation_without_changing_the_plan() {
    let g = corridor();
    for threads in [1, 2] {
        let proving = PlahxConfig {
            threads,
            ..PlahxConfig::default()
        };
        let r = run(&g, &proving, &RunLimits::default()).unwrap();
        assert_eq!((r.cost, r.lower_bound), (Some(13), Some(13)));
        assert_eq!(r.stop_reason, StopReason::Optimal);
        assert_eq!(r.generations, 1);
        assert!(r.local_searches_skipped > 0, "{r:?}");
        // Without the test, generation 1 searches every member and the first cheapest plan
        // is the same.
        let exhaustive = PlahxConfig {
            stop_at_optimum: false,
            generations: 1,
            polish_expansions: 0,
            ..proving.clone()
        };
        let full = run(&g, &exhaustive, &RunLimits::default()).unwrap();
        assert_eq!(full.local_searches_skipped, 0);
        assert!(full.local_searches > r.local_searches);
        assert_eq!((full.plan, full.source), (r.plan, r.source));
    }
}

#[test]
fn archived_plans_lose_their_redundant_steps() {
    // Generated Blocks task 6 of `bench generate --seed 17`: the population's first plans
    // unstack and restack a block they did not need to move.
    let p = "(define (problem p) (:domain bw) (:objects b1 b2 b3 b4)
      (:init (on b1 b3) (on b2 b1) (on b4 b2) (ontable b3) (clear b4) (handempty))
      (:goal (and (on b2 b1) (on b3 b2) (on b4 b3))))";
    let (_, g) = task(BLOCKS, p);
    let config = PlahxConfig {
        seed: 1,
        ..PlahxConfig::default()
    };
    let r = run(&g, &config, &RunLimits::default()).unwrap();
    assert!(r.eliminated_steps > 0, "{r:?}");
    let view = crate::search::SearchTask::new(&g);
    for archived in &r.archive {
        let end = g.simulate(&archived.plan).unwrap();
        assert!(g.is_goal(&end));
        let again = crate::search::eliminate_redundant_actions(&view, &archived.plan);
        assert_eq!(
            again, archived.plan,
            "an archived plan still had redundant steps"
        );
    }
    let kept = PlahxConfig {
        eliminate_redundant: false,
        ..config
    };
    let raw = run(&g, &kept, &RunLimits::default()).unwrap();
    assert_eq!(raw.eliminated_steps, 0);
    assert!(r.cost <= raw.cost, "{:?} > {:?}", r.cost, raw.cost);
}

#[test]
fn a_population_without_a_plan_is_rescued_by_the_greedy_probe() {
    // Reversing a tower of 9: random half-size subspaces without growth lack some of the
    // put-downs and pick-ups every plan needs, so the control run finds nothing in three
    // generations; rescued after the first, the last member searches the probe plan's
    // subspace and the run has a plan no costlier than the probe's.
    let (lifted, g) = task(BLOCKS, &blocks_problem(9));
    let base = PlahxConfig {
        seed: 3,
        seeding: Seeding::Random,
        variation: Variation::Paper,
        generations: 3,
        stall_generations: 0,
        fallback: false,
        polish_expansions: 0,
        ..PlahxConfig::default()
    };
    let control = run(
        &g,
        &PlahxConfig {
            rescue_after: 0,
            ..base.clone()
        },
        &RunLimits::default(),
    )
    .unwrap();
    assert!(control.plan.is_none(), "{:?}", control.cost);
    assert_eq!(control.probe_cost, None);
    let rescued = run(
        &g,
        &PlahxConfig {
            rescue_after: 1,
            ..base
        },
        &RunLimits::default(),
    )
    .unwrap();
    let probe = rescued.probe_cost.expect("the probe solves a tower of 9");
    let cost = rescued
        .cost
        .expect("the rescued member's subspace holds the probe's plan");
    assert!(cost <= probe, "{cost} > probe {probe}");
    assert!(
        rescued.f_global.iter().all(|p| p.generation >= 2),
        "{:?}",
        rescued.f_global
    );
    // `probe` only when the rescued member found the probe's plan again; a plan as cheap
    // from a member the rescue did not touch is the population's.
    let expected_source = |s: &PlanSource| match s {
        PlanSource::Probe => cost == probe,
        PlanSource::Population { .. } => true,
        _ => false,
    };
    assert!(
        rescued.source.as_ref().is_some_and(expected_source),
        "{:?}",
        rescued.source
    );
    let v = validate_names(&lifted, &names(&g, rescued.plan.as_ref().unwrap())).unwrap();
    assert!(v.is_valid(), "{v}");
}

#[test]
fn a_seeking_member_finds_a_first_plan_the_bound_would_prune() {
    // f_global = 5 lies below the corridor's only plan (13 steps): an improving search of
    // the whole corridor can return nothing, a seeking one returns that plan. Its cost is
    // then no new f_global, but the member holds a plan to recombine.
    let g = corridor();
    let ctx = IslandContext::new(&g, &PlahxConfig::default());
    let job = |seeking| SearchJob {
        island: 0,
        generation: 2,
        index: 0,
        subspace: (0..g.actions.len() as u32).collect(),
        bound: 5,
        widening: Widening::default(),
        seeking,
    };
    let mut workspace = ctx.workspace();
    let improving = job(false).run(&ctx, None, &mut workspace);
    assert!(improving.plan.is_none() && improving.fitness.unsolved);
    let seeking = job(true).run(&ctx, None, &mut workspace);
    let (plan, cost) = seeking.plan.expect("GBFS walks the corridor");
    assert_eq!((plan.len(), cost), (13, 13));
    assert!(!seeking.fitness.unsolved);
}

#[test]
fn members_keep_seeking_only_by_default() {
    assert!(PlahxConfig::default().keep_seeking);
    assert!(!PlahxConfig::paper().keep_seeking);
    let off: PlahxConfig = PlahxConfig::from_toml_over("keep_seeking = false", None).unwrap();
    assert!(!off.keep_seeking);
}
